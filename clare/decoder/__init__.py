"""The semantic decoder D_phi (thesis 3.5.1): sentence embedding -> exploration label.

- :mod:`clare.decoder.data`: exploration pairs (``clare sentences --explore``) as embeddings and
  target arrays, embeddings cached on disk.
- :mod:`clare.decoder.model`: the MLP with its four heads and the loss of equation 3.13.
- :mod:`clare.decoder.train`: Adam training with per-epoch validation losses.
- :mod:`clare.decoder.metrics`: centroid error, top-m IoU, accuracies, and the baselines.
- :mod:`clare.decoder.io`: weights in safetensors, metadata in JSON.
- :mod:`clare.decoder.figures`: figures 3.3/3.4 (validation loss) and 3.5 (predicted grids).
"""
