"""Segmenter choices scored on the val views: inputs, exports, the fine pass's window, the verifier's fusion."""
