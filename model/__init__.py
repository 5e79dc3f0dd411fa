"""vfa.model"""
