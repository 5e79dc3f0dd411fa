"""vfa.sim"""
