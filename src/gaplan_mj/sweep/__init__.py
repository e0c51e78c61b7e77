"""Experiments at scale: sweep files of scenarios, problem sets, settings and seeds run
as one-process trials on a local pool or Ray (``gaplan-sweep``), reported as tables,
plots and OMPL benchmark logs, and Optuna studies over the planner's keys
(``gaplan-tune``). This layer sits beside the CLI: it calls `gaplan_mj.run` and no
other layer calls it."""
