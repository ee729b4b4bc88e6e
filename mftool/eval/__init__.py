"""Quality reports against the simulator's ground truth (floor 4; with sim, the only readers of /gt/)."""
