"""selector: spectral peaks become modes (paper §4.2–4.3); persisted in the disk cache."""

from __future__ import annotations

from vfxmodal.extract import extract_shapes, select_peaks
from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.peaks import parse_frequency_list


class Selector(NodeType):
    op = "selector"
    doc = "Picks peaks automatically in [fmin, fmax] or at explicit frequencies/ranges; outputs the modes."
    inputs = {"bank": Input("bank", "the mode bank")}
    params = {
        "fmin": Param("float", None, "lowest frequency searched", units="Hz"),
        "fmax": Param("float", None, "highest frequency searched (default Nyquist)", units="Hz"),
        "count": Param("int", 5, "modes picked automatically"),
        "freqs": Param("str", None, "explicit frequencies and ranges, e.g. '64,128' or '72-92'"),
        "prominence": Param("float", 3.0, "minimum prominence of an automatic peak", units="dB"),
    }
    output = "modes"
    version = 2  # 2: shape tests, pole fit, quality figures (cache entries of 1 are not reused)
    persist = True

    def compute(self, ctx):
        freqs = ctx.value("freqs")
        peaks = select_peaks(
            ctx.input("bank"),
            ctx.value("fmin"),
            ctx.value("fmax"),
            ctx.value("count"),
            parse_frequency_list(freqs) if freqs else None,
            ctx.value("prominence"),
        )
        return extract_shapes(ctx.input("bank"), peaks)


NODE = Selector
