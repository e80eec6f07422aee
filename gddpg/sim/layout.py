"""The assembly env's state layout (``AssemblyEnv.get_state()``, SI units), by name.

The trajectory optimizer's callers read the state through these (its cost the
point errors, :func:`gddpg.sim.supervisor.state_without_wrench` everything
before the wrench).
"""

STATE_JOINT_POSITIONS = slice(0, 6)  # rad
STATE_JOINT_VELOCITIES = slice(6, 12)  # rad/s
STATE_POINT_ERRORS = slice(12, 21)  # the three cost points of the part minus their seated targets (true hole), m, 3 x 3
STATE_WRENCH = slice(21, 27)  # wrist force (N) and torque (N m), sensor frame (the paper keeps F/T in the state)
STATE_DIM = 27

__all__ = ["STATE_DIM", "STATE_JOINT_POSITIONS", "STATE_JOINT_VELOCITIES", "STATE_POINT_ERRORS", "STATE_WRENCH"]
