"""Evaluation: episodes per house and MPP, every method through the same runner, SR and SPL
tables like the paper's (V-B)."""
