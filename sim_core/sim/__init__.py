"""Simulation machinery: RK4, the compiled time loop, steering laws, the case and the results."""
