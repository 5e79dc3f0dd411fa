"""The offline designs: squaring-up, LQR, SPR/LTR, OBLTR, rd2, rd3, rd-r, filters,
certificates, Riccati, the design registry and its defaults.
"""
