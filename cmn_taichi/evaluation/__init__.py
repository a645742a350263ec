"""Evaluation: the method table, the run builder, the lockstep runner and its recorders; the
experiment engine (an :class:`~cmn_taichi.evaluation.spec.EvaluationSpec` run by an
:class:`~cmn_taichi.evaluation.experiment.Experiment` into a run folder, which ``evaluate`` and
:class:`~cmn_taichi.evaluation.reproduction.Reproduction` drive); episodes watched one by one
(:mod:`~cmn_taichi.evaluation.navigation`, which ``navigate`` drives); SR and SPL tables like
the paper's (V-B), its figures and animations."""
