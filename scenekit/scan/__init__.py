"""scenekit.scan."""
