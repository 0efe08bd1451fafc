"""Output at the edges: VTU frames, CSV probes, checkpoints, plots."""
