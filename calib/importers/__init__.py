"""Importers that turn other calibration formats into a calib.Rig."""
