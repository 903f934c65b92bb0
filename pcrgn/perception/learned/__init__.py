"""The learned instance segmenter (paper, Section 4.1): data, model, training, evaluation.

Torch is imported only by the modules that need it (`model`, `loss`, `train`, `runtime`), so
the category table and the collector import without it.
"""
