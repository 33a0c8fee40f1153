"""The values the tools and the tests share with each other and with the C++
processes, each in one place on the Python side: LCM channel names, gait ids,
and the SCHED_FIFO priorities `tools/hexapod run` gives the processes it starts.

The C++ side has its own one home, common/include/hexapod/channels.hpp, and
tests/python/test_one_home.py checks that the two agree and that no other file
of tools/ or tests/ spells a channel name out (docs and comments may).
"""
import functools

# LCM channels (README, "Channels").
JOINT_TARGETS = "HEXAPOD_JOINT_TARGETS"        # hexapod.joint_targets_t, controller -> simulator
STATE = "HEXAPOD_STATE"                        # hexapod.robot_state_t, simulator -> everyone
TERRAIN = "HEXAPOD_TERRAIN"                    # hexapod.terrain_under_feet_t, simulator -> everyone, steps and heightfields
CPG = "HEXAPOD_CPG"                            # hexapod.cpg_state_t, controller -> everyone
GAIT_COMMAND = "HEXAPOD_GAIT_COMMAND"          # hexapod.gait_command_t (deprecated), anyone -> controller
GAIT_COMMAND_V2 = "HEXAPOD_GAIT_COMMAND_V2"    # hexapod.gait_command_v2_t, anyone -> controller
LEG_COMMAND = "HEXAPOD_LEG_COMMAND"            # hexapod.leg_command_t, anyone -> controller and simulator
CONTROLLER_STATS = "HEXAPOD_CONTROLLER_STATS"  # hexapod.loop_stats_t, about 1 Hz
SIM_STATS = "HEXAPOD_SIM_STATS"                # hexapod.loop_stats_t, about 1 Hz
# tools/hexapod run's marks at a run's start and end (raw bytes, not an LCM type).
RUN_MARK = "HEXAPOD_RUN_MARK"

# Every channel the processes publish or listen on, in the README's order.
CHANNELS = (JOINT_TARGETS, STATE, TERRAIN, CPG, GAIT_COMMAND, GAIT_COMMAND_V2, LEG_COMMAND, CONTROLLER_STATS, SIM_STATS)
# Channels more than one sender may publish on in one run (the controller's schedule and a
# script both send leg commands): their seq is each sender's own, so a jump is no loss.
SHARED_CHANNELS = (LEG_COMMAND,)

# controller.feedback.law's values, as common/src/config.cpp accepts them (the C++
# parser is the authority; tests/python/test_one_home.py checks the two agree).
FEEDBACK_LAWS = ("open_loop", "tegotae", "phase_reset", "surface")

# SCHED_FIFO priorities of what `run` starts under chrt (as root). The processes'
# own requests are in common/include/hexapod/channels.hpp (controller 80, its
# loop one above, simulator 10 in real time). The logger is put above the
# simulator in real time and above both producers in lock-step, so that a burst
# is written before the next one comes (run.py says what was measured).
LOGGER_FIFO_PRIORITY = 20
LOCKSTEP_FIFO_PRIORITY = 30
LOCKSTEP_LOGGER_FIFO_PRIORITY = 31
# The real-time tests' stall observers (tests/system/conftest.py): the highest
# priority, above everything the processes and the logger ask for.
STALL_OBSERVER_FIFO_PRIORITY = 99


@functools.lru_cache(maxsize=None)
def gait_ids() -> dict:
    """{"tripod": 0, ...} from the generated type's constants (joint_targets_t.TRIPOD, ...).

    A function, not a module constant, so that importing this module does not
    need a build (`tools/hexapod COMMAND --help` works before one).
    """
    from . import paths
    paths.use_generated_types()
    from hexapod import joint_targets_t
    return {name.lower(): getattr(joint_targets_t, name) for name in ("TRIPOD", "RIPPLE", "WAVE", "STAND")}


def gait_names() -> dict:
    """{0: "tripod", ...}: gait_ids() inverted."""
    return {num: name for name, num in gait_ids().items()}
