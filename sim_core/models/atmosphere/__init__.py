"""Atmosphere models: the US76 reference and the tabulated profile the simulator reads."""
