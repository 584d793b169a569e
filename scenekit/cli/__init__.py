"""scenekit.cli."""
