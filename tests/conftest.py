"""Shared fixtures: the real iCub model, built once per test session."""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def icub():
    from walktune import load_robot

    return load_robot("icub")


# The slow set, beside the tests marked `slow` in their own files: each of these took 12 s or more, or
# shares a fixture that does (several processes, Ray, signals and resumes, whole campaigns, real videos). `scripts/test.sh` leaves
# them out; `scripts/test.sh --all` and CI run them. A name that matches no test is an error.
SLOW = {
    "test_campaign.py": {"test_sigint_then_sigkill_then_resume_gives_exact_budgets_and_no_repeats"},
    "test_dashboard.py": {"test_a_running_tune_is_seen_live_in_the_browser_on_loopback_only"},
    "test_execution.py": {"test_a_dead_worker_returns_its_job_as_lost_and_is_replaced",
                          "test_ga_study_is_identical_on_serial_and_process_executors",
                          "test_ray_executor_on_two_cpus_gives_the_serial_results",
                          "test_steady_state_study_keeps_every_worker_busy",
                          "test_workers_run_one_blas_thread_and_keep_their_context"},
    "test_fidelity.py": {"test_asynchronous_promotion_on_two_workers"},
    "test_lost_work.py": {"test_a_killed_ray_actor_is_replaced_and_its_evaluation_rerun",
                          "test_a_killed_worker_in_a_campaign_costs_no_evaluation",
                          "test_a_killed_worker_process_is_replaced_and_its_evaluation_rerun",
                          "test_a_point_lost_on_every_attempt_fails_its_study_and_resumes_later"},
    "test_optimisers.py": {"test_same_seed_same_points_across_processes",
                           "test_same_seed_same_points_different_seed_different_points"},
    "test_ray_safety.py": {"test_a_local_ray_tune_listens_on_loopback_only",
                           "test_a_tune_joins_a_ray_cluster_through_address"},
    "test_render.py": {"test_render_cli_picks_an_offscreen_backend_itself", "test_video_and_gif_are_written"},
    "test_robust_default.py": {"test_a_robots_imported_gains_start_a_tune_in_the_wide_box",
                               "test_a_small_robust_tune_beats_a_nominal_one_on_held_out_draws"},
    "test_report.py": {"test_report_counts_runs_that_never_walked",
                       "test_report_of_a_real_campaign_has_every_table_number_from_the_store",
                       "test_report_of_a_real_campaign_has_non_empty_images_and_a_linked_report",
                       "test_real_campaign_stores_the_real_walks",
                       "test_report_of_a_single_real_study",
                       "test_report_of_a_task_study_counts_the_share_of_trials_walked_and_cpu_seconds"},
    "test_signals.py": {"test_a_population_or_budget_that_would_exhaust_memory_is_refused_at_once",
                        "test_sigterm_stops_a_parallel_tune_at_once_and_it_resumes_to_its_budget",
                        "test_sigterm_stops_a_tune_stuck_inside_one_evaluation"},
    "test_study_files.py": {"test_two_concurrent_resumes_the_second_is_refused_and_the_first_ends_with_its_budget",
                            "test_old_schema_1_studies_stay_readable_and_resume_after_migration"},
    "test_tasks.py": {"test_every_gain_vector_of_a_study_meets_the_same_perturbation_draws",
                      "test_a_tune_on_a_task_file_scores_as_the_same_options_and_stores_its_task"},
    "test_tune_cli.py": {"test_bad_settings_exit_2_with_one_line", "test_existing_study_without_resume_exits_2",
                         "test_paper_preset_sets_the_paper_settings_and_explicit_options_win",
                         "test_resume_with_other_settings_exits_2",
                         "test_resuming_a_finished_study_only_writes_its_outputs",
                         "test_sigint_then_resume_ends_with_the_budget_and_the_uninterrupted_points",
                         "test_sigkill_then_resume_ends_with_the_budget_and_the_uninterrupted_points",
                         "test_steady_state_study_killed_and_resumed_keeps_exactly_the_budget",
                         "test_unreadable_and_missing_studies_exit_2"},
    "test_tune_robust.py": {"test_robust_evaluation_scores_the_mean_of_k_perturbed_walks"},
    "test_validate.py": {"test_tracking_data_is_mean_and_std_across_runs", "test_validate_cli_json",
                         "test_validate_runs_each_kind_and_the_combination",
                         "test_validation_runs_on_the_executors_with_the_same_report"},
    "test_whole_body_qp.py": {"test_a_step_lowers_the_task_errors_within_the_velocity_bounds"},
}


@pytest.hookimpl(tryfirst=True)  # before `-m` deselects by marker
def pytest_collection_modifyitems(config, items):
    modules = {}
    for item in items:
        names = SLOW.get(item.path.name, ())
        if getattr(item, "originalname", item.name) in names:
            item.add_marker(pytest.mark.slow)
        if names and getattr(item, "module", None) is not None:
            modules[item.path.name] = item.module
    missing = sorted(f"{f}::{n}" for f, module in modules.items() for n in SLOW[f] if not hasattr(module, n))
    if missing:
        raise pytest.UsageError(f"tests/conftest.py SLOW names tests that do not exist: {', '.join(missing)}")
