"""Importers that turn other scanner/mapping formats into a scenekit scan bundle."""
