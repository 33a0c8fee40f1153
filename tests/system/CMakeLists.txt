# Whole-system tests: real processes (logger, simulator, controller) talking
# over LCM in a network namespace each test makes for itself (named as root,
# rootless otherwise: tools/hexapod_tools/netns.py), driven through
# `tools/hexapod run`. They run under ctest with the project's Python.
set(HEXAPOD_PYTHON "${PROJECT_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH "Python of the tools' virtual environment")
# pytest exits 0 when everything it selected was skipped (no root, no multicast
# route, a tool missing); tests/system/conftest.py then exits with this code
# instead, so that ctest reports the test as skipped, not passed. 77 is the
# automake convention for a skipped test.
set(HEXAPOD_SYSTEM_TEST_SKIP_CODE 77)

# `selector` picks one test (or class) in `file`; "" runs the whole file.
function(hexapod_system_test name file selector labels)
  set(target ${CMAKE_CURRENT_SOURCE_DIR}/${file})
  if(selector)
    set(target ${target}::${selector})
  endif()
  add_test(NAME system.${name}
    COMMAND ${HEXAPOD_PYTHON} -m pytest -q -rs -p no:cacheprovider ${target})
  # Real-time runs measure timing: they run alone, not beside other tests.
  if("realtime" IN_LIST labels)
    set_tests_properties(system.${name} PROPERTIES RUN_SERIAL TRUE)
  endif()
  # Label sched_fifo: the test's bounds are a claim about real-time priority,
  # which a process without it cannot meet on a busy machine; conftest.py skips
  # it where SCHED_FIFO cannot be had (no root, no RLIMIT_RTPRIO).
  set(needs "")
  if("sched_fifo" IN_LIST labels)
    list(APPEND needs sched_fifo)
  endif()
  # Label realtime: deadlines the machine itself must keep; conftest.py reports
  # a failure as a skip when the hypervisor took the CPU meanwhile (steal).
  if("realtime" IN_LIST labels)
    list(APPEND needs realtime)
  endif()
  string(REPLACE ";" "," needs "${needs}")
  set_tests_properties(system.${name} PROPERTIES
    LABELS "${labels}"
    ENVIRONMENT "HEXAPOD_BUILD_DIR=${CMAKE_BINARY_DIR};HEXAPOD_TEST_OUT=${CMAKE_BINARY_DIR}/test-runs;HEXAPOD_SKIP_EXIT_CODE=${HEXAPOD_SYSTEM_TEST_SKIP_CODE};HEXAPOD_TEST_NEEDS=${needs}"
    SKIP_RETURN_CODE ${HEXAPOD_SYSTEM_TEST_SKIP_CODE}
    TIMEOUT 300)
endfunction()

hexapod_system_test(lockstep_tripod_10s test_run.py test_lockstep_tripod_walks_forward_with_a_complete_log integration)
hexapod_system_test(rollout test_rollout.py "" integration)
hexapod_system_test(stall_guard test_stall_guard.py "" integration)
hexapod_system_test(realtime_100hz test_run.py test_realtime_overruns_stay_under_one_percent[100] "integration;realtime")
hexapod_system_test(realtime_1khz test_run.py test_realtime_overruns_stay_under_one_percent[1000] "integration;realtime;sched_fifo")
hexapod_system_test(realtime_learned_tripod test_run.py test_a_learned_library_walks_in_real_time_at_the_cost_of_transport_the_learning_found[tripod] "integration;realtime")
hexapod_system_test(realtime_learned_ripple test_run.py test_a_learned_library_walks_in_real_time_at_the_cost_of_transport_the_learning_found[ripple] "integration;realtime")
hexapod_system_test(gait_command_from_python test_run.py test_a_gait_command_from_python_changes_the_gait "integration;realtime")
hexapod_system_test(gait_command_v2_from_python test_run.py test_a_version_two_command_from_python_turns_the_robot "integration;realtime")
hexapod_system_test(leg_command_from_python test_run.py test_a_leg_command_from_python_makes_the_leg_limp_and_the_robot_walk_on_five_legs "integration;realtime")
hexapod_system_test(controller_sigkill test_run.py test_a_killed_controller_fails_the_run_and_keeps_the_log "integration;realtime")
hexapod_system_test(bad_inputs test_bad_inputs.py "" integration)
hexapod_system_test(two_hosts test_two_hosts.py test_controller_on_another_host_walks_the_robot_with_a_complete_log integration)
hexapod_system_test(ten_runs_back_to_back test_run.py test_ten_runs_back_to_back_each_log_every_message integration)
hexapod_system_test(log_tools_on_a_run test_log_tools_on_runs.py "" integration)
# Issue 9: failure modes end to end (tests/system/test_reliability.py; docs/reliability.md).
hexapod_system_test(controller_loss test_reliability.py test_controller_killed_mid_walk_then_restarted "integration;realtime")
hexapod_system_test(invalid_messages_live test_reliability.py test_invalid_and_wrong_type_messages_on_a_live_lockstep_run_change_nothing integration)
hexapod_system_test(target_loss_10pct test_reliability.py test_ten_percent_target_loss_still_walks_within_ten_percent_of_the_speed integration)
hexapod_system_test(unprivileged test_reliability.py test_processes_run_as_nobody_and_carry_on_without_realtime_priority "integration;realtime")
hexapod_system_test(gait_command_burst test_reliability.py test_a_burst_of_gait_commands_is_mostly_refused "integration;realtime")
hexapod_system_test(walking_each_gait_20s test_walking.py TestEachGait integration)
hexapod_system_test(walking_transitions test_walking.py TestTransitions integration)
hexapod_system_test(walking_speed_from_period test_walking.py test_doubling_the_period_halves_the_speed integration)
hexapod_system_test(walking_convergence_from_random_phases test_walking.py test_lags_converge_from_random_phases integration)
# Issue 13: a second clone at another path, default preset: the same run bit for
# bit, and replay --check across the two builds.
hexapod_system_test(two_builds_same_run test_two_builds.py "" integration)
hexapod_system_test(falls test_falls.py "" integration)
# A logger kept off the CPU loses nothing of a lock-step run (its deep queue), and the control with LCM's queue of 30 does.
hexapod_system_test(logger_queue test_logger_queue.py "" integration)
# Issue 17: the live bridge to Foxglove (tests/system/test_foxglove_bridge.py) and lcm-spy seen working under Xvfb.
hexapod_system_test(foxglove_bridge_realtime test_foxglove_bridge.py test_a_client_gets_every_schema_and_the_states_of_a_realtime_run_and_a_client_that_never_reads_changes_nothing "integration;realtime")
hexapod_system_test(foxglove_bridge_loopback test_foxglove_bridge.py test_binding_beyond_loopback_needs_allow_remote integration)
hexapod_system_test(foxglove_bridge_playback test_foxglove_bridge.py test_a_log_played_back_reaches_a_client_whole integration)
# Its traffic is a real-time run, whose deadlines the run checks too: labelled realtime (run alone, steal/load guard).
hexapod_system_test(lcm_spy_screenshot test_spy_screenshot.py "" "integration;realtime")
