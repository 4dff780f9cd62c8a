"""Results and their formats: the Results of a run (results), the signal stores (store), results folders written
whole or not at all (rundir), signal files (exports), metrics, plots, the checks of the sections a run uses after
its last step (validate), the JSON schema of the diagram format (schema), and Ctrl-C/SIGTERM during a run
(interrupts).

May import: runner.model, runner.plan."""
