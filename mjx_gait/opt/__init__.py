"""The optimisers: one interface, its registry and generation step, the algorithms and their
operators, scalarisation, hypervolume. Imports `mjx_gait.sim` (its evaluation too), never
`mjx_gait.app`."""
