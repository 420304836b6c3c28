"""The optimisers: one interface, its registry and generation step, the algorithms and their
operators, scalarisation, hypervolume. Imports `mjx_gait.sim` (and `mjx_gait.evaluate`), never
`mjx_gait.app`."""
