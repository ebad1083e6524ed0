"""The uncertainty model: Table 5.1 dispersions and the dispersed atmosphere (thesis 5.1)."""
