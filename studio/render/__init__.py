"""Blender Cycles rendering: scenes, gobo planes, hull casters, compositing. The only place that converts OpenCV cameras to Blender."""
