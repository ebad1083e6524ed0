"""Powered Explicit Guidance, the industry baseline: thrust integrals, the cycle, the flight."""
