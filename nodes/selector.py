"""selector: spectral peaks become modes (paper §4.2–4.3); persisted in the disk cache."""

from __future__ import annotations

from vfxmodal.errors import VfxmodalError
from vfxmodal.graph import Input, NodeType, Param
from vfxmodal.math.defaults import DEFAULT_COUNT, DEFAULT_PROMINENCE_DB
from vfxmodal.math.extract import check_selection, select_modes
from vfxmodal.math.peaks import parse_frequency_list
from vfxmodal.values import Facts


class Selector(NodeType):
    op = "selector"
    doc = "Picks peaks automatically in [fmin, fmax] or at explicit frequencies/ranges; outputs the modes."
    inputs = {"bank": Input("bank", "the mode bank")}
    params = {
        "fmin": Param("float", None, "lowest frequency searched", units="Hz", min=0),
        "fmax": Param("float", None, "highest frequency searched (default Nyquist)", units="Hz", min=0, above=True),
        "count": Param("int", DEFAULT_COUNT, "modes picked automatically", min=1, max=64),
        "freqs": Param(
            "frequencies",
            None,
            "explicit frequencies and ranges, e.g. 600, [64, 128] or '72-92' (given, they replace the fmin/fmax band)",
        ),
        "prominence": Param(
            "float", DEFAULT_PROMINENCE_DB, "minimum prominence of an automatic peak", units="dB", min=0
        ),
    }
    output = "modes"
    version = 3  # 3: shapes at full resolution and the objects (2: shape tests, pole fit, quality figures)
    persist = True

    def check(self, chk):
        p = chk.params
        try:
            freqs = parse_frequency_list(p["freqs"]) if p["freqs"] else None
        except VfxmodalError as exc:
            chk.problem("freqs", str(exc).removeprefix("freqs: "))
            return
        fps = chk.facts("bank").fps
        fmin, fmax = _band(p)
        if freqs and (p["fmin"] is not None or p["fmax"] is not None):
            chk.warn("freqs", "the frequencies given replace the fmin/fmax band")
        try:
            check_selection(fps or float("inf"), fmin, fmax, p["count"], freqs)
        except VfxmodalError as exc:
            name = exc.param if exc.param in self.params else "freqs" if freqs else "fmin"
            chk.problem(name, str(exc).removeprefix(f"{name}: "))

    def facts(self, chk):
        bank = chk.facts("bank")
        return Facts(fps=bank.fps, size=bank.size)

    def compute(self, ctx):
        freqs = ctx.value("freqs")
        fmin, fmax = _band({name: ctx.value(name) for name in ("freqs", "fmin", "fmax")})
        _, modes = select_modes(
            ctx.input("bank"),
            fmin=fmin,
            fmax=fmax,
            count=ctx.value("count"),
            freqs=parse_frequency_list(freqs) if freqs else None,
            min_prominence_db=ctx.value("prominence"),
        )
        return modes


def _band(params) -> tuple[float | None, float | None]:
    """The fmin/fmax band searched: none when explicit frequencies are given (they replace it, so a
    --set of freqs on a shot with a band needs no second --set)."""
    return (None, None) if params["freqs"] else (params["fmin"], params["fmax"])


NODE = Selector
