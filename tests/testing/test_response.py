"""The closed-loop record's command-to-effect delays: from a command's arrival to the first state stamped after it."""

import numpy as np

from flutter_ros.analysis.trajectory import Trajectory
from flutter_ros.testing.response import command_effect_delays


def test_each_command_is_reflected_by_the_next_state() -> None:
    t = np.arange(10) * 0.002  # states at 500 Hz
    zeros = np.zeros(t.size)
    commands = np.array([0.0005, 0.004, 0.0041, 0.0175, 0.05])  # the last one after every state: no effect
    run = Trajectory.from_fin_arrays(t, zeros, zeros, zeros, zeros,
                                     signals={"offset_cmd": (commands, np.zeros(commands.size))})
    np.testing.assert_allclose(command_effect_delays(run), [0.0015, 0.002, 0.0019, 0.0005], atol=1e-15)
    assert command_effect_delays(Trajectory.from_fin_arrays(t, zeros, zeros, zeros, zeros, signals={
        "offset_cmd": (np.empty(0), np.empty(0))})).size == 0
