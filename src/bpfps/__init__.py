"""bpfps: dual-manipulator path planning with BPFPS-RRT on Pinocchio + Coal."""
