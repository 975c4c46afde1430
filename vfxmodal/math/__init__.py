"""The math layer: plain functions and classes over arrays, no graph and no files.

Displacement (:mod:`.pyramid`, :mod:`.flow`), spectra and peak picking (:mod:`.spectra`,
:mod:`.peaks`, :mod:`.shapes`, :mod:`.modal_fit`), the analysis pipeline (:mod:`.extract`),
dynamics (:mod:`.simulate`), synthesis and warping (:mod:`.synthesis`), keyframe curves
(:mod:`.curves`), colour (:mod:`.colour`), point tracking (:mod:`.track`) and synthetic ground truth
(:mod:`.synthetic`).
"""
