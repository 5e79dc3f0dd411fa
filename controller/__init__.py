"""vfa.controller"""
