"""PoreSPH: incompressible SPH for water waves over and through porous media."""

__version__ = "0.1.0"
