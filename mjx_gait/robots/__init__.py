"""The shipped robots (package data), one folder each: ``<name>/robot.yaml`` and its MJCF.

``robot: <name>`` in a config reads ``mjx_gait/robots/<name>/robot.yaml``
(:mod:`mjx_gait.sim.robot`; docs/robots.md). No code lives here.
"""
