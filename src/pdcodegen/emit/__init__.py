"""Emit stage (placeholder until the code generator lands)."""
