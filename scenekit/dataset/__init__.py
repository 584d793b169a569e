"""scenekit.dataset."""
