"""Physical models, one per module: constants, frames, gravity, atmosphere, aerodynamics,
propulsion, trim, the equations of motion, orbit and targets (thesis chapter 3, 4.1)."""
