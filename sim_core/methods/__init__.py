"""The methods that fly a case: openloop, optimize, free_control, pc, pc_optimal, peg, nn."""
