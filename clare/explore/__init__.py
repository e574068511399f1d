"""Single-stage language-guided exploration (thesis chapter 3): exploration labels.

- :mod:`clare.explore.labels`: the label (ROI grid, colour, count, confidence, size label) and
  its seeded sampler (thesis 3.2).
- :mod:`clare.explore.render`: the label's grid as a PNG image.
- :mod:`clare.explore.describe`: the offline generator (templates and lexicons, held out by
  template and lexicon) writing the sentence engine's JSONL.
- :mod:`clare.explore.prompt`: the thesis's prompt template (3.2) and the LLM route.

Nothing here imports torch; the decoder D_phi lives in :mod:`clare.decoder`.
"""
