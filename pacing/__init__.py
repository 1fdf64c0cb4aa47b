"""Optimal pacing and forward simulation of track-cycling pursuits.

The model is Lukes, Hart & Haake (2012), "An analytical model for track cycling", Proc IMechE
Part P 226:143-151, doi:10.1177/1754337111433242.
"""

__version__ = "0.1.0"
