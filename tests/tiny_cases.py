"""The tiny cases the tests run, one text each (tests/conftest.py makes fixtures of them).

All are the same tank: 0.3 x 0.2 m, 0.1 m of water, dr = 0.02 m (228 particles: fluid
105, wall 37, dummy 86), with or without a solitary wave a = 0.02 m; but for PADDLE (a
1 m flume) and BREAKWATER (below).
"""

_TANK = """\
name = "{name}"
[domain]
length = 0.3
height = 0.2
particle_spacing = 0.02
water_depth = 0.1
"""

_WAVE = """\
[wave]
kind = "solitary"
amplitude = 0.02
crest_x = 0.15
"""

_GAUGES = """\
[gauges]
x = [0.1, 0.25]
"""

# the wave for 1 s, an output every 0.01 s, no figures (the command line's tests)
SOLITARY = _TANK.format(name="tiny") + _WAVE + """\
[time]
end = 1.0
[output]
interval = 0.01
plots = false
""" + _GAUGES

# the wave for 120 fixed steps, a checkpoint every 20 (restarts, kills, stops, locks)
RESTART = _TANK.format(name="tiny") + _WAVE + """\
[time]
end = 0.12
stepping = "fixed"
[output]
interval = 0.01
plots = false
checkpoint_interval = 0.02
""" + _GAUGES

# still water for 0.02 s, with the figures (the output files' tests)
STILL = _TANK.format(name="tiny") + """\
[time]
end = 0.02
[output]
interval = 0.01
""" + _GAUGES

# still water for 50 fixed steps, a checkpoint every 10, the domain open 5 cm above the
# walls (the outflow tests throw a droplet out of it)
DROPLET = _TANK.format(name="droplet") + """\
[time]
end = 0.05
stepping = "fixed"
[output]
interval = 0.01
plots = false
checkpoint_interval = 0.01
[outflow]
top_margin = 0.05
"""

# a piston paddle making a regular wave in a 1 m tank, 120 fixed steps (the flume's
# restarts); no ramp, so that the paddle moves from the first step
PADDLE = """\
name = "paddle"
[domain]
length = 1.0
height = 0.2
particle_spacing = 0.02
water_depth = 0.1
[time]
end = 0.12
stepping = "fixed"
[paddle]
x = 0.1
height = 0.01
period = 0.8
ramp = 0.0
[[damping]]
x = [0.6, 1.0]
[output]
interval = 0.01
plots = false
checkpoint_interval = 0.02
"""


# an emerged porous breakwater of pore-velocity advection (cases/breakwater_porous.toml's
# structure in a 2 m tank of still water, dr = 0.02 m): the still-water level crosses
# the medium, whose lattice is about dr / sqrt(n); format with end (the run's time.end)
BREAKWATER = """\
name = "breakwater"
[domain]
length = 2.0
height = 0.4
particle_spacing = 0.02
water_depth = 0.2
[time]
end = {end}
[porous]
model = "volume_averaged"
advection = "pore"
[[porous.zones]]
name = "breakwater"
x = [0.9, 1.1]
y = [0.0, 0.3]
material = {{ closure = "huang_van_gent", porosity = 0.45, grain_diameter = 0.015 }}
"""
