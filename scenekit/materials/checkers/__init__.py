"""scenekit.materials.checkers."""
