"""Neural-network guidance (thesis 4.3): network, model file, training sets, the flight."""
