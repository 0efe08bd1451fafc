"""Shapes of porous zones: point location and signed distance, compiled."""
