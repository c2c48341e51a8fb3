"""
Test-wide environment (before any test imports rclpy or matplotlib), the tiers, the ROS fixtures.

The tiers (markers in pytest.ini): every test gets the kind of its file,
by the file's name (KINDS) or, for a name no pattern matches, by what the
file imports, so a new file has a tier without an edit here; `fast` is
`unit` without `slow`.  A test in a unit file that takes a ROS fixture, or
carries the `ros` marker itself (it starts a node's process), is `ros`.
"""
import fnmatch
import functools
import os
from pathlib import Path
import sys

import pytest
from ros_domains import take_domain

# The tests import flexbeam_sim from this checkout, also where it is not installed.
REPO = str(Path(__file__).resolve().parents[1])
if REPO not in sys.path:
    sys.path.insert(0, REPO)

# A domain of its own per pytest process (and one per test that asks with
# take_domain()), so parallel runs on one machine do not see each other's
# nodes; 0 is the default that stray ROS processes use.
os.environ['ROS_DOMAIN_ID'] = str(take_domain())
# Discovery traffic stays on the loopback interface.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['RMW_IMPLEMENTATION'] = 'rmw_fastrtps_cpp'
# No display on CI.
os.environ['MPLBACKEND'] = 'Agg'

# (file name pattern, kind), the first match wins.
KINDS = (
    ('test_flake8.py', 'lint'), ('test_pep257.py', 'lint'), ('test_harness.py', 'lint'),
    ('test_cli_*.py', 'cli'),
    ('test_nodes_*.py', 'ros'),
    ('test_package*.py', 'package'),
    ('test_tools_*.py', 'tools'),
    ('test_benchmarks_*.py', 'tools'),      # a benchmark's own arithmetic, tested
    # the ROS-free core (its layers: docs/architecture.md) and the oracles it is checked by
    ('test_model_*.py', 'unit'), ('test_planning_*.py', 'unit'), ('test_sim_*.py', 'unit'),
    ('test_bag_*.py', 'unit'), ('test_oracles.py', 'unit'),
)
ROS_FIXTURES = {'make_sim', 'ros', 'domain', 'module_domain'}
# Unit tests that take more than about half a second alone on the shared 2-core machine
# (`file::test`, all its cases, or `file::test[case]`): slow, so not fast.
# A test may also carry @pytest.mark.slow itself.
SLOW = (
    'test_bag_fuzz.py::test_random_damage_costs_only_what_it_touched',
    'test_bag_recover.py::test_a_cut_recording_becomes_a_complete_indexed_copy',
    'test_identify_reader.py::test_without_commands_the_measured_hub_angle_drives_the_model',
    'test_model_arm_effects.py::'
    'test_coulomb_friction_takes_a_hermite_arms_momentum_at_the_sliding_torque',
    'test_model_arm_effects.py::'
    'test_friction_slows_the_torque_driven_flexible_arm_as_it_does_the_rigid_one',
    'test_model_arm_effects.py::test_pi_velocity_loop_step_response_on_the_rigid_arm',
    'test_model_batch.py::test_a_batch_equals_the_arms_stepped_one_by_one[damped-torque]',
    'test_model_batch.py::test_a_batch_equals_the_arms_stepped_one_by_one[fast_spin-torque]',
    'test_model_batch.py::test_a_batch_equals_the_arms_stepped_one_by_one[payload-torque]',
    'test_model_batch.py::test_a_batch_equals_the_arms_stepped_one_by_one[rayleigh-torque]',
    'test_model_batch.py::test_a_batch_equals_the_arms_stepped_one_by_one[thesis-torque]',
    'test_model_batch.py::test_a_batch_equals_the_arms_stepped_one_by_one[thesis-velocity]',
    'test_model_batch.py::test_groups_of_different_plants_equal_their_arms_stepped_one_by_one',
    'test_model_compile.py::test_sparse_modes_match_the_dense_eigensolver',
    'test_model_exact_held.py::test_a_held_stretch_is_the_undamped_rows_solved_to_40_digits',
    'test_model_exact_held.py::test_the_exact_run_does_not_depend_on_the_step',
    'test_model_exact_held.py::test_the_gauss_steps_converge_to_the_exact_run',
    'test_model_fd.py::test_fd_leaves_no_first_mode_residual_with_its_own_final_time',
    'test_model_fd.py::test_rigid_limit_torque_is_rigid_inertia_times_acceleration',
    'test_model_fd.py::test_smooth_maneuver_converges_at_second_order',
    'test_model_fd.py::test_thesis_pulse_tip_deflection_converges',
    'test_model_fine_grid.py::test_a_free_beam_keeps_its_energy_on_the_finest_grid',
    'test_model_fine_grid.py::test_the_finite_differences_improve_up_to_their_cap',
    'test_model_fine_grid.py::test_the_pulse_error_does_not_grow_with_the_grid',
    'test_model_hard_cases.py::test_stiff_and_very_soft_beams_match_the_exact_solution',
    'test_model_hermite.py::test_fine_grid_steps_are_the_dense_stage_solves',
    'test_model_hermite.py::test_light_hub_in_torque_mode_keeps_its_energy_at_large_steps[20]',
    'test_model_hermite.py::'
    'test_simulate_runs_hermite_and_its_smooth_maneuver_error_is_fourth_order_in_the_grid',
    'test_model_hermite.py::test_torque_drive_reproduces_the_velocity_drive_motion',
    'test_model_interface.py::'
    'test_two_states_stepped_alternately_on_one_model_match_each_alone[coupled-_spin_up-hermite]',
    'test_model_interface.py::'
    'test_two_states_stepped_alternately_on_one_model_match_each_alone[payload-_push-hermite]',
    'test_model_large_deflection.py::test_free_beam_keeps_its_energy_to_fourth_order',
    'test_model_large_deflection.py::test_linear_limit_to_rounding',
    'test_model_large_deflection.py::test_the_simulator_runs_it_step_by_step',
    'test_model_large_deflection.py::test_time_error_is_fourth_order_on_a_spinning_beam',
    'test_model_modal.py::test_mode_shapes_stay_orthonormal_and_finite_for_60_modes',
    'test_model_scenes.py::'
    'test_a_held_spin_runs_with_the_matrix_of_that_spin_whatever_the_alignment',
    'test_model_scenes.py::'
    'test_extension_static_stretch_under_steady_spin_matches_the_closed_form',
    'test_model_scenes.py::test_planner_cancels_the_mode_of_the_stiffened_model',
    'test_model_scenes.py::test_rigid_scene_torque_is_rigid_inertia_times_acceleration',
    'test_model_scenes.py::test_stiffening_refactors_against_the_net_stiffness_of_the_lowest_mode',
    'test_model_smooth_stages.py::test_a_fine_grid_takes_a_smooth_stretch_without_rounding_loss',
    'test_model_smooth_stages.py::'
    'test_a_smooth_trajectory_converges_at_fourth_order_against_the_same_grid',
    'test_model_smooth_stages.py::test_a_smoothed_pulse_run_converges_faster_than_second_order',
    'test_model_stick_slip.py::test_a_flexible_arm_sticks_at_every_arrival_phase_below_breakaway',
    'test_model_transition.py::test_every_scheme_and_a_fine_grid[hermite-exact]',
    'test_oracles.py::test_rayleigh_matches_finite_elements_for_thick_beams',
    'test_oracles.py::test_rotating_matches_finite_elements_with_geometric_stiffness',
    'test_oracles.py::test_rotating_series_reproduces_the_published_table_to_4_digits',
    'test_oracles.py::test_sample_variance_bounds_hold_the_variance_as_often_as_they_say',
    'test_oracles.py::test_stick_slip_hub_with_a_beam_and_no_friction_is_the_modal_superposition',
    'test_planning_accuracy.py::'
    'test_an_unreachable_or_invalid_target_is_refused_with_what_can_be_had[1e-09-most accurate]',
    'test_planning_accuracy.py::'
    'test_every_pick_lies_on_the_pareto_front_of_the_cost_table[scenes/fast_spin.yaml-20.0-0.01]',
    'test_planning_accuracy.py::test_every_registered_method_is_a_candidate',
    'test_planning_accuracy.py::test_the_pick_follows_the_scene_not_the_thesis',
    'test_planning_accuracy.py::test_the_pick_holds_the_first_frequencies_on_the_thesis',
    'test_planning_accuracy.py::test_the_pick_holds_the_in_plane_frequency_at_high_spin',
    'test_planning_accuracy.py::test_the_pick_holds_the_tip_deflection_on_the_thesis_pulse',
    'test_planning_accuracy.py::'
    'test_the_pick_says_the_measured_linear_model_error_and_the_remedy_below_it',
    'test_planning_accuracy.py::'
    'test_the_tip_error_estimate_tracks_the_true_error_on_the_thesis_pulse',
    'test_planning_lqr.py::test_on_a_beam_10_percent_softer_the_tip_settles_under_a_millimetre',
    'test_planning_lqr.py::'
    'test_the_law_turns_the_simulated_arm_and_leaves_the_tip_under_a_millimetre',
    'test_planning_planner.py::test_grid_plan_uses_the_grid_frequency',
    'test_planning_planner.py::'
    'test_stiffened_scene_torque_is_what_the_simulator_measures_and_says_where_from',
    'test_planning_sensitivity.py::'
    'test_residual_under_frequency_error_matches_the_modal_simulation',
    'test_planning_sensitivity.py::'
    'test_robust_picks_the_shortest_plan_that_keeps_the_residual_under_the_threshold',
    'test_planning_sensitivity.py::test_robust_with_a_fixed_final_time_only_chooses_the_shape',
    'test_planning_sensitivity.py::'
    'test_the_printed_plan_shows_every_shape_at_the_frequency_errors',
    'test_sim_advance.py::test_a_grid_too_fine_for_a_dense_product_steps_one_by_one',
    'test_sim_advance.py::test_held_velocities[coupled]',
    'test_sim_advance.py::test_takes_products_says_when_held_stretches_may_go_as_products',
    'test_sim_derived_limits.py::test_no_allowed_step_from_rest_faults_the_model',
    'test_sim_description.py::'
    'test_forward_kinematics_puts_each_segment_end_on_the_centre_line[40-201]',
    'test_sim_exact_held.py::test_hermite_exact_at_1_ms_is_the_converged_run',
    'test_sim_exact_held.py::test_the_gauss_error_falls_monotonically_as_the_step_shrinks',
    'test_sim_gym_env.py::test_the_lqr_policy_turns_the_arm_through_the_env',
    'test_sim_gym_env.py::test_the_vector_env_equals_single_envs_to_round_off',
    'test_sim_hostile_commands.py::test_a_long_trajectory_with_a_nan_is_refused_in_a_few_words',
    'test_sim_sensors.py::test_noise_has_the_seeded_variance_and_bias',
    'test_sim_simulator.py::test_a_geometrically_exact_beam_gets_no_linear_model_warning',
    'test_sim_simulator.py::'
    'test_diagnostics_warn_once_the_tip_passes_where_the_linear_model_misses_the_target',
    'test_sim_swap_energy.py::'
    'test_a_grid_change_keeps_the_beam_energy_within_the_grids_difference[hermite-exact]',
    'test_sim_swap_energy.py::'
    'test_a_grid_change_keeps_the_beam_energy_within_the_grids_difference[hermite]',
    'test_sim_swap_energy.py::test_a_time_step_change_keeps_the_beam_energy[steps2-fd-ghost]',
    'test_sim_swap_energy.py::test_a_time_step_change_keeps_the_beam_energy[steps2-fd-staggered]',
    'test_sim_swap_energy.py::test_a_time_step_change_keeps_the_beam_energy[steps2-hermite-exact]',
    'test_sim_swap_energy.py::test_a_time_step_change_keeps_the_beam_energy[steps2-hermite]',
    'test_sim_swap_energy.py::test_a_time_step_change_keeps_the_beam_energy[steps2-thesis]',
    'test_sim_swap_energy.py::test_the_issues_swaps_leave_the_arms_energy_where_it_was',
    'test_sim_trajectory.py::test_a_smooth_cubic_trajectory_leaves_no_impulse_in_the_hub_torque',
    'test_sim_trajectory_limits.py::test_a_gentle_cubic_is_taken_and_runs_without_a_fault',
)


# A file named after no layer gets its kind from what it imports.
CLI_WORDS, ROS_WORDS = ('cli_support',), ('rclpy', 'ros_harness', 'flexbeam_sim.nodes')


@functools.lru_cache(maxsize=None)
def kind_of(path: Path) -> str:
    """Give the kind of the tests in a file: by its name (KINDS), else by what it imports."""
    kind = next((kind for pattern, kind in KINDS if fnmatch.fnmatch(path.name, pattern)), None)
    if kind is not None:
        return kind
    text = path.read_text(errors='replace')
    return ('cli' if any(word in text for word in CLI_WORDS) else
            'ros' if any(word in text for word in ROS_WORDS) else 'unit')


def kind_of_test(path: Path, fixtures, marks) -> str:
    """Give one test's kind: its file's, or ros for a ROS test in a unit file (docstring)."""
    kind = kind_of(path)
    if kind == 'unit' and ('ros' in marks or ROS_FIXTURES & set(fixtures)):
        return 'ros'
    return kind


def _slow_entries(item):
    name = f'{item.path.name}::{getattr(item, "originalname", item.name)}'
    return {name, f'{item.path.name}::{item.name}'} & set(SLOW)


@pytest.hookimpl(tryfirst=True)     # before -m deselects by the markers
def pytest_collection_modifyitems(config, items):
    matched = set()
    for item in items:
        entries = _slow_entries(item)
        matched |= entries
        if entries:
            item.add_marker('slow')
        marks = {mark.name for mark in item.iter_markers()}
        kind = kind_of_test(item.path, item.fixturenames, marks)
        item.add_marker(kind)
        if kind == 'unit' and 'slow' not in marks:
            item.add_marker('fast')
    # a renamed test would leave the table silently: say so when its file was collected whole
    whole = {Path(arg).name for arg in config.args if '::' not in arg and arg.endswith('.py')}
    if any(Path(arg).is_dir() for arg in config.args if '::' not in arg):
        whole |= {item.path.name for item in items}
    stale = [e for e in SLOW if e.split('::')[0] in whole and e not in matched]
    if stale and not config.getoption('keyword'):
        raise pytest.UsageError(f'conftest.py SLOW names tests that do not exist (renamed? '
                                f'update the entries): {stale}')


def pytest_ignore_collect(collection_path, config):
    """Leave out, without importing them, the files whose kind -m rules out (cheaper -m fast)."""
    expression = config.getoption('markexpr', '')
    if not expression or not fnmatch.fnmatch(collection_path.name, 'test_*.py') \
            or not collection_path.is_file():
        return None
    kind = kind_of(collection_path)
    if kind == 'unit':
        return None         # a unit file may hold ros tests (kind_of_test): collect it
    try:
        from _pytest.mark.expression import Expression
        compiled = Expression.compile(expression)
    except Exception:       # noqa: BLE001 - pytest reports a bad expression itself
        return None
    # whatever else a test is marked, it is of this kind and never fast
    for slow in (False, True):
        if compiled.evaluate(lambda name, **_: name == kind or (name == 'slow' and slow)):
            return None
    return True


@pytest.fixture
def make_sim():
    """Make ros_harness.SimHarness(**params) on call; all closed at the end of the test."""
    from ros_harness import SimHarness  # imports rclpy: after the environment above
    sims = []

    def make(**params):
        sims.append(SimHarness(**params))
        return sims[-1]
    yield make
    for sim in sims:
        sim.close()


@pytest.fixture
def ros():
    """Yield (context, domain): an rclpy context on a domain of its own."""
    from ros_harness import ros_context
    with ros_context() as context_and_domain:
        yield context_and_domain


@pytest.fixture
def domain():
    """Yield a ROS domain id of its own, for the ros2 processes a test starts."""
    from ros_harness import ros_domain
    with ros_domain() as taken:
        yield taken


@pytest.fixture(scope='module')
def module_domain():
    """Yield a ROS domain id for a module's ros2 processes (one simulator for all its tests)."""
    from ros_harness import ros_domain
    with ros_domain() as taken:
        yield taken
