"""Analysis of a design: margins and crossovers, gang of six, frequency analysis, the design
summary, integrator counts.
"""
