"""vfa.codegen"""
