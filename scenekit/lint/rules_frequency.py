"""SK2xx: ITU materials must be defined where Sionna RT evaluates them.

Sionna evaluates every *used* ITU material at 3.5 GHz while loading (SK201), and again at
each ``scene.frequency`` the user sets (SK202, for the configured frequency or band). It
compares in float32, which :meth:`ItuMaterial.is_defined_at` reproduces exactly.
"""

from __future__ import annotations

from scenekit.lint.context import Context, Material
from scenekit.materials.itu import DEFAULT_FREQUENCY_HZ


def _ghz(f_hz: float) -> str:
    return f"{f_hz / 1e9:.10g} GHz"


def check(ctx: Context) -> None:
    """Run SK201 and SK202 on the materials that shapes use."""
    table = ctx.settings.itu_table
    if table is None:
        return
    distinct: dict[int, Material] = {}
    for shape in ctx.shapes:
        m = shape.material
        if m is not None:
            distinct.setdefault(id(m), m)
    used = [m for m in distinct.values() if m.is_itu]
    freq = ctx.settings.frequency_hz
    band = ctx.settings.band_hz
    for m in used:
        if m.itu_type is None or m.itu_type not in table:
            continue
        itu = table.get(m.itu_type)
        elem, attr = (m.itu_type_elem, "value") if m.itu_type_elem is not None else (m.elem, "id")
        if not itu.is_defined_at(DEFAULT_FREQUENCY_HZ):
            ctx.report(
                "SK201",
                elem,
                f'ITU material "{m.itu_type}" is not defined at 3.5 GHz, where Sionna RT '
                f"evaluates it while loading (valid: {itu.describe_bands()}); the scene cannot "
                "be loaded",
                attr=attr,
            )
            continue
        if freq is not None and freq != DEFAULT_FREQUENCY_HZ and not itu.is_defined_at(freq):
            ctx.report("SK202", elem, _message(m.itu_type, freq, itu), attr=attr)
        if band is not None:
            lo, hi = band
            bad = _band_gap(itu, lo, hi)
            if bad is not None:
                ctx.report(
                    "SK202",
                    elem,
                    f'ITU material "{m.itu_type}" is not defined over the whole band '
                    f"{_ghz(lo)}-{_ghz(hi)} ({bad}; valid: {itu.describe_bands()})",
                    attr=attr,
                )


def _message(name: str, f_hz: float, itu: object) -> str:
    from scenekit.materials.itu import ItuMaterial, sionna_frequency_ghz

    assert isinstance(itu, ItuMaterial)
    nominal = any(b.f_min_hz <= f_hz <= b.f_max_hz for b in itu.bands)
    msg = f'ITU material "{name}" is not defined at {_ghz(f_hz)} (valid: {itu.describe_bands()})'
    if nominal:
        msg += (
            f"; Sionna RT computes in float32, where this is {sionna_frequency_ghz(f_hz):.9g} GHz, "
            "just past the band edge: stay slightly inside it"
        )
    return msg


def _band_gap(itu: object, lo: float, hi: float) -> str | None:
    """Why ``[lo, hi]`` [Hz] is not fully covered, or None when it is."""
    from scenekit.materials.itu import ItuMaterial

    assert isinstance(itu, ItuMaterial)
    for edge in (lo, hi):
        if not itu.is_defined_at(edge):
            return f"undefined at {_ghz(edge)}"
    for r_lo, r_hi in itu.ranges_ghz():
        if r_lo * 1e9 * (1 - 1e-9) <= lo and hi <= r_hi * 1e9 * (1 + 1e-9):
            return None
    return "there is a gap between its bands inside the band"
