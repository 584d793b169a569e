"""scenekit.materials."""
