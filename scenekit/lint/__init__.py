"""scenekit.lint."""
