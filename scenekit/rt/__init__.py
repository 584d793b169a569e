"""scenekit.rt."""
