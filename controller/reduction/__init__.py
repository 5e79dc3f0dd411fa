"""Large plants: balanced reduction and output selection (section 4.3.2, Appendix C).
"""
