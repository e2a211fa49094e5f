"""Robot backends: a flat IR score -> joint trajectories for a robot.

Modules, in data-flow order:

- ``robots``      the robot registry and descriptions (``robots/<name>/robot.toml``)
- ``rewrite``     DOF rewrite rules declared by a description (Score -> Score, diagnostics)
- ``kinematics``  the placo model: segment forward kinematics and the axis-align IK solve
- ``seeds``       per-robot seed tables (best joints per discrete direction, floors)
- ``collision``   self-collision checks on primitive shapes
- ``motion``      key frames -> minimum-jerk moves, retimed to the limits, sampled
- ``trajectory``  the Trajectory result, its formats, and the ``check_limits`` gate
- ``compile``     ``compile_gesture``: the stages above in order
- ``commands``    ``laban robots`` and ``laban compile``

Nothing here imports placo/pinocchio/numpy at package import time: ``robots``,
``trajectory`` and ``commands`` stay light; see docs/backends.md.
"""
