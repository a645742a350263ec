"""The modified discrete Bayes filter on coarse maps (paper IV-C): NumPy reference and Taichi
kernels."""
