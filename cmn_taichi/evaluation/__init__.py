"""Evaluation: the method table, the run builder, and the experiment engine (an
:class:`~cmn_taichi.evaluation.spec.EvaluationSpec` run by an
:class:`~cmn_taichi.evaluation.experiment.Experiment` into a run folder), every method through
the same runner, SR and SPL tables like the paper's (V-B)."""
