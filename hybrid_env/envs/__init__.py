"""Gymnasium environments of the work cell."""
