"""The analysis's defaults, in one light module: the CLI builds its help from them and the shot
nodes their parameters without importing the analysis (numba, scipy.fft, scipy.ndimage: about
0.2 s of every command's start-up, a render's included)."""

#: default σ of the contrast-weighted filter, as a fraction of the larger frame dimension
DEFAULT_SIGMA = 0.03
#: modes picked automatically, unless told otherwise
DEFAULT_COUNT = 5
#: minimum prominence of an automatically picked peak in the detection spectrum, dB
DEFAULT_PROMINENCE_DB = 3.0
