"""What a run means: metrics, snapshots, spectra, sweeps, frequency analysis, the
assumptions of a law on a true plant, ``vfa analyze``.
"""
