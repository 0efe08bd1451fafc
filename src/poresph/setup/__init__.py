"""Turning a validated case into particles: lattice, walls and dummy rows, initial waves."""
