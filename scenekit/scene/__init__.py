"""scenekit.scene."""
