"""Sensors of the multimodal twin that need no ray tracer: LiDAR ray casting (Open3D), voxels.

Cameras are rendered by Sionna RT's Mitsuba renderer in :mod:`scenekit.rt.sensors`.
"""
