"""Studies: the study file (study_spec), its designs (study_design), the table store (study_store), the executors
(study_exec) and a worker's run (study_worker), the summary and its plots (study_summary, study_plots), the
runner itself (study) and its command (study_cli), and parameter sweeps (sweep).

May import: runner.model, runner.plan, runner.results, runner.run."""
