"""Atomic outputs for viz: the same helpers as pmke's own (one implementation)."""

from pmke.io.staging import staged, write_text_atomic

__all__ = ["staged", "write_text_atomic"]
