"""``python -m scenekit ...``: the same CLI as the ``scenekit`` console script."""

from scenekit.cli.main import app

app()
