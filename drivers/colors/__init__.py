"""Colour files for the camera blobfinder (see ais.drivers.camera_source)."""
