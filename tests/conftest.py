"""Shared fixtures: the FMUs are built once per session by the project's own build command."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
sys.path.insert(0, str(TESTS))


@pytest.fixture(scope="session", autouse=True)
def fmu_cache(tmp_path_factory) -> Path:
    """The FMU extraction cache (orchestrator.fmu_cache) of the whole session, in a temporary folder: the
    tests never write into the user's own cache; the commands they start inherit it."""
    root = tmp_path_factory.mktemp("fmu_cache") / "cache"  # not made here: the engine makes it private
    previous = os.environ.get("AUV_COSIM_FMU_CACHE")
    os.environ["AUV_COSIM_FMU_CACHE"] = str(root)
    yield root
    if previous is None:
        os.environ.pop("AUV_COSIM_FMU_CACHE", None)
    else:
        os.environ["AUV_COSIM_FMU_CACHE"] = previous


@pytest.fixture(scope="session")
def fmu_paths() -> dict[str, Path]:
    """Model identifier -> path of every FMU, built (or found current) in build/fmus."""
    from fmus.build import build_all

    paths = build_all(ROOT / "build" / "fmus", log=None)
    return {p.stem: p for p in paths}


@pytest.fixture(scope="session")
def c_fmus(fmu_paths) -> dict[str, Path]:
    """Model identifier -> path of every C twin (fmus/build_c.py), built (or found current) in build/fmus beside
    the Python ones."""
    from fmus.build_c import build_c_fmus

    return {p.stem: p for p in build_c_fmus(ROOT / "build" / "fmus", log=None)}


@pytest.fixture(scope="session")
def host(tmp_path_factory) -> Path:
    """The project's plain C host (fmus/c_fmu/host.c, tests/c_host.py), compiled once per session."""
    from c_host import compile_host

    return compile_host(tmp_path_factory.mktemp("host"))


@pytest.fixture(scope="session")
def hostile(tmp_path_factory) -> Path:
    """The hostile C FMU (tests/hostile.py: fault modes chosen by its parameters), built once per session."""
    from hostile import build_hostile_c_fmu

    return build_hostile_c_fmu(tmp_path_factory.mktemp("hostile"))


@pytest.fixture(scope="session")
def probe_fmu(tmp_path_factory) -> Path:
    """The default probe FMU Probe.fmu (tests/probe.py, tests/test_fmus/probe.c), built once per session; the
    variants a test needs it builds itself."""
    from probe import build_probe_fmu

    return build_probe_fmu(tmp_path_factory.mktemp("probe"))


@pytest.fixture
def fmu(fmu_paths):
    """Factory for standalone FMU instances, freed at the end of the test."""
    from fmu_harness import StandaloneFmu

    made = []

    def make(name: str, instance_name: str = "fmu") -> StandaloneFmu:
        instance = StandaloneFmu(fmu_paths[name], instance_name)
        made.append(instance)
        return instance

    yield make
    for instance in made:
        instance.free()


@pytest.fixture(scope="session")
def blocks(tmp_path_factory) -> dict[str, Path]:
    """The master's test blocks (integrator and gain, tests/test_fmus), built once per session."""
    from fmus.build import FmuSource, build_fmu

    dest = tmp_path_factory.mktemp("test_fmus")
    out = {}
    for script, name in (
        ("mastertest_integrator_fmu.py", "MasterTestIntegrator"),
        ("mastertest_gain_fmu.py", "MasterTestGain"),
    ):
        out[name], _ = build_fmu(FmuSource(TESTS / "test_fmus" / script, name), dest)
    from hostile import build_c_integrator_fmu

    out["CIntegrator"] = build_c_integrator_fmu(dest)
    return out


# ----------------------------------------------------------------------------------------------- markers
# Which tests are slow, use valgrind or start a Dask cluster (the markers of pyproject.toml): one table, so
# that `pytest -m "not slow"` (the fast subset, README "Tests") stays under a minute on 2 cores. A module
# maps to "*" (every test in it) or to test function names (every parametrization of each). Measured with
# `pytest --durations=0`: a test is slow when it takes more than about 2 s of wall time, or sets up a
# fixture that does (the first user of a session fixture pays for the build). valgrind and cluster tests
# are slow too.
SLOW: dict[str, str | set[str]] = {
    "test_ablation.py": {
        "test_the_overrides_reach_the_cosimulation_and_change_the_run",
    },
    "test_animate.py": {
        "test_a_frame_changes_with_the_attitude_alone",
        "test_animate_writes_a_gif_with_the_frames_asked_for",
        "test_compare_animates_the_controllers_of_a_scene_side_by_side",
    },
    "test_api_docs.py": {
        "test_the_examples_of_api_md_run_in_order",
    },
    "test_bad_parameters.py": {
        "test_bad_parameter_fails_initialization_with_its_name",
    },
    "test_c_cores.py": {
        "test_c_closed_loop_equals_the_python_closed_loop_bit_for_bit_over_100_s",
        "test_controller_options_and_varying_steps_equal_python_bit_for_bit",
        "test_controllers_replaying_a_real_closed_loop_equal_python_bit_for_bit",
        "test_dynamics_equal_python_bit_for_bit",
        "test_every_parameter_check_says_what_python_says",
        "test_kinematics_equal_python_bit_for_bit",
        "test_plant_over_100_s_of_scene_1_with_held_inputs_equals_python_bit_for_bit",
        "test_plant_substeps_modes_and_clipping_equal_python",
        "test_reference_paths_equal_python_bit_for_bit",
        "test_scalar_helpers_equal_python_bit_for_bit",
        "test_thrust_limiting_with_compensation_equals_python",
        "test_values_are_spelled_as_python_repr_and_format_g",
    },
    "test_c_twins.py": {
        "test_a_bad_parameter_is_the_python_twins_message_as_an_fmi2_error",
        "test_a_plain_c_host_runs_the_all_c_loop_as_the_python_system",
        "test_libcosim_runs_the_c_twins_as_our_master_does_with_jacobi",
        "test_the_all_c_closed_loop_follows_the_python_one",
        "test_the_c_twin_declares_its_python_twins_interface_element_for_element",
        "test_the_c_twin_exports_the_fmi2_functions_and_nothing_else",
        "test_the_c_twin_gives_its_python_twins_outputs_bit_for_bit_standalone",
        "test_the_c_twin_passes_fmpys_validation_and_fmutools_check",
        "test_the_c_twins_build_byte_for_byte_reproducibly",
        "test_the_c_twins_fmu_state_takes_a_run_over_bit_for_bit",
        "test_the_mixed_systems_run_and_follow_the_python_one",
    },
    "test_cli.py": {
        "test_a_run_that_failed_keeps_its_line_in_the_metrics_tables",
        "test_cli_reports_a_bad_system_with_file_and_exit_code",
        "test_cli_run_takes_parameter_sets_and_single_values",
        "test_cli_runs_scene_1_with_each_controller",
        "test_compare_runs_the_matrix_in_parallel_and_writes_metrics_and_figures",
        "test_run_matrix_returns_the_outcomes_in_the_order_of_the_tasks",
        "test_validate_passes_every_fmu_and_system_and_flags_a_broken_one",
    },
    "test_command_line.py": {
        "test_a_command_that_builds_nothing_imports_no_builder_or_engine",
        "test_every_subcommand_has_a_description_examples_and_the_common_options",
        "test_one_fmu_runs_on_its_own_with_the_outputs_of_a_system_run",
        "test_quiet_and_verbose_set_what_reaches_stderr",
        "test_systems_writes_runnable_files_into_results_and_refresh_is_the_only_way_to_the_committed_ones",
    },
    "test_control_closed_loop.py": {
        "test_paper_dlismc_and_pid_also_track_scene_2_within_30_s",
        "test_tuned_dlismc_brings_scene_2_position_error_below_half_a_metre_within_30_s",
        "test_tuned_dlpid_tracks_scene_2_by_the_end_of_the_run",
    },
    "test_controller_fmus.py": {
        "test_bad_controller_parameter_fails_initialization_with_its_name",
        "test_controller_fmu_validates_and_declares_its_interface",
        "test_get_and_set_fmu_state_restores_a_run_bit_for_bit",
    },
    "test_csv_writer.py": {
        "test_a_results_file_is_the_same_whichever_process_formats_each_block",
    },
    "test_disturbance_c_fmu.py": {
        "test_archive_is_deterministic_and_its_sources_rebuild_the_binary",
        "test_build_is_byte_reproducible_and_skips_when_current",
        "test_outputs_equal_the_python_fmu_at_every_communication_point",
    },
    "test_disturbance_fmu.py": {
        "test_band_limited_noise_has_the_set_rms_and_is_reproducible_by_seed",
    },
    "test_docs.py": {
        "test_no_reference_leaves_the_project",
    },
    "test_engine_structure.py": {
        "test_a_system_file_is_read_without_loading_the_fmu_layer_or_the_algorithms",
        "test_signal_handlers_are_installed_in_one_module",
    },
    "test_examples.py": "*",
    "test_fmi3.py": {
        "test_an_fmi3_integrator_in_a_loop_with_an_fmi2_gain_follows_the_exact_recurrence",
    },
    "test_fmi_semantics.py": {
        "test_a_value_the_fmu_ignored_is_an_error_naming_it",
        "test_an_fmu_that_asks_to_stop_ends_the_run_cleanly_at_its_last_successful_time_as_fmpy_does",
        "test_the_command_line_records_integer_boolean_and_string_outputs",
    },
    "test_fmu_build.py": {
        "test_a_stale_fmu_beside_a_current_one_in_one_process_is_refused",
        "test_build_all_lists_every_block",
        "test_build_is_reproducible_and_skips_what_is_current",
        "test_every_fmu_validates_with_no_problems",
        "test_fmus_run_in_a_plain_fmpy_process_that_cannot_import_our_package",
        "test_many_instances_of_each_fmu_in_one_process_keep_the_slave_module_alive",
    },
    "test_fmu_cache.py": {
        "test_python_keeps_its_bytecode_in_an_entry",
    },
    "test_fmu_library.py": {
        "test_a_c_host_without_python_runs_the_fmu_and_agrees_with_fmpy",
        "test_ctrl_c_inside_an_fmu_reaches_the_python_host",
        "test_processes_that_load_run_and_free_every_fmu_all_exit_0",
    },
    "test_fmu_units.py": {
        "test_a_value_just_outside_a_declared_bound_is_refused_by_the_fmu",
        "test_every_fmu_is_clean_for_fmpy_and_fmutool",
        "test_fmutool_check_finds_a_misplaced_unit_definitions_element",
    },
    "test_hardening.py": {
        "test_a_full_disk_keeps_every_whole_row_and_records_no_space_left",
        "test_a_link_planted_in_the_output_folder_is_never_written_through",
        "test_a_run_that_fails_on_its_arguments_says_so_in_one_line_and_creates_no_output_folder",
        "test_a_study_file_that_is_not_utf8_is_one_line",
        "test_figures_animations_and_the_applications_files_are_never_written_through_a_link",
        "test_out_naming_a_file_and_a_system_file_that_is_not_utf8_are_one_line_errors",
        "test_run_refuses_another_runs_results_and_force_replaces_only_the_files_a_run_writes",
        "test_the_root_and_system_folders_are_refused_as_outputs",
        "test_two_runs_into_one_folder_at_once_do_not_both_run",
    },
    "test_layers.py": {
        "test_a_layer_imports_only_the_layers_below_it",
        "test_no_package_has_an_import_cycle",
    },
    "test_numpy_baseline.py": "*",
    "test_pid_controllers.py": {
        "test_pid_step_response_of_each_channel_matches_the_discrete_pid_formula",
    },
    "test_plant_fmu.py": {
        "test_roll_responds_to_surge_thrust_through_the_propeller_reaction_torque",
    },
    "test_plots.py": "*",
    "test_probe_fmu.py": {
        "test_a_build_with_100000_variables_loads_and_steps",
        "test_every_variant_is_valid_against_fmpys_schema_and_checks",
    },
    "test_reproduction.py": "*",  # its tests read runs a module fixture computes for all of them
    "test_robustness.py": {
        "test_a_doStep_stuck_in_native_code_ends_the_process_with_results_saved",
        "test_a_hostile_archive_is_refused_before_extraction_and_nothing_is_left",
        "test_the_c_disturbance_swapped_in_by_its_source_gives_the_same_trajectory",
    },
    "test_ssp_archive.py": {
        "test_libcosim_runs_the_exported_archive_with_the_masters_jacobi_trajectory",
    },
    "test_supervision.py": {
        "test_a_signal_to_the_process_group_ends_a_run_as_interrupted_with_every_step_saved",
        "test_an_fmu_that_kills_its_process_in_doStep_leaves_a_crashed_run_record",
        "test_ctrl_c_on_a_sweep_is_one_line_not_the_workers_tracebacks",
        "test_ctrl_c_on_compare_stops_every_worker_and_exits_130",
        "test_sigkill_of_the_command_stops_its_simulation_too",
        "test_sigkill_of_the_simulating_process_is_recorded_as_a_crash",
        "test_the_step_timeout_covers_every_fmi_call",
    },
    "test_user_errors.py": {
        "test_a_misspelt_name_on_the_command_line_suggests_the_closest",
        "test_a_rejected_plant_parameter_reads_as_the_plants_own_sentence",
    },
    "test_verification.py": "*",  # its tests read runs a module fixture computes for all of them
}
VALGRIND: dict[str, str | set[str]] = {
    "test_c_twins.py": {"test_every_c_fmu_is_valgrind_clean_in_the_plain_c_host"},
    "test_disturbance_c_fmu.py": {"test_a_plain_c_host_runs_the_fmu_cleanly_and_under_valgrind"},
    "test_fmu_library.py": {"test_valgrind_sees_pythonfmus_exit_fault_and_nothing_in_our_library"},
}
CLUSTER: dict[str, str | set[str]] = {
    "test_sweep.py": "*",
    "test_isolated_worker.py": "*",
    "test_tune.py": "*",
}


def _listed(table: dict[str, str | set[str]], module: str, name: str) -> bool:
    names = table.get(module)
    return names == "*" or (names is not None and name in names)


def pytest_collection_modifyitems(config, items) -> None:
    """Add the markers of the tables above; a name in a table that its module does not define is an error
    (a renamed test would silently join the fast subset)."""
    checked: set[str] = set()
    for item in items:
        module = item.path.name
        name = getattr(item, "originalname", None) or item.name.split("[")[0]
        if module not in checked and getattr(item, "module", None) is not None:
            checked.add(module)
            for table in (SLOW, VALGRIND, CLUSTER):
                names = table.get(module)
                missing = sorted(n for n in (names if isinstance(names, set) else ()) if not hasattr(item.module, n))
                if missing:
                    raise pytest.UsageError(f"tests/conftest.py marks tests that {module} does not define: {missing}")
        marks = [mark for mark, table in (("valgrind", VALGRIND), ("cluster", CLUSTER)) if _listed(table, module, name)]
        for mark in marks:
            item.add_marker(getattr(pytest.mark, mark))
        if marks or _listed(SLOW, module, name):
            item.add_marker(pytest.mark.slow)
