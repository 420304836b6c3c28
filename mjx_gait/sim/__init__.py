"""The simulated robot: genes, CPG, model, randomised worlds, physics backends, measures and
devices. Imports nothing of `mjx_gait.opt` or `mjx_gait.app`."""
