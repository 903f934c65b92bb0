"""The learned instance segmenter (paper, Section 4.1): data, model, training, evaluation, the
second look at each detection (`verifier`) and the runtime behind the `Segmenter` interface.

Torch is imported by every module that holds, trains, runs or scores the network, and by every
module that imports one of those. The category table (`categories`), the COCO helpers (`coco`),
the image downsampling (`image`), the collector (`collect`, `views`) and the 8-bit export
(`quantize`) import without it.
"""
