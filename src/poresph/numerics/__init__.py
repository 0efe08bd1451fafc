"""Numerics: neighbour search, the pressure Poisson system, free-surface detection."""
