"""The ITU-R P.2040 material table that Sionna RT uses, as data, without importing Sionna.

The table lives in ``material_tables/itu_p2040.toml``. Each material has an ordered list of
bands; a band gives ``eps_r = a * f_GHz**b`` and ``sigma = c * f_GHz**d`` [S/m] on the
inclusive range ``f_min_ghz <= f_GHz <= f_max_ghz``. The first matching band wins and gaps are
undefined, exactly as in ``sionna.rt.radio_materials.itu.itu_material()``.

Sionna holds the frequency as a float32 ``mi.Float`` and compares in float32, so exact band
edges can fail: ``scene.frequency = 60e9`` on marble raises, because 60e9 [Hz] becomes
60.0000038 GHz. This module reproduces that arithmetic bit for bit (see
:func:`sionna_frequency_ghz`), so ``is_defined_at`` agrees with Sionna, edges included.
"""

from __future__ import annotations

import difflib
import functools
import math
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from scenekit.errors import FrequencyError, MaterialError
from scenekit.resources import material_tables_dir
from scenekit.tomlfile import load_toml

__all__ = [
    "DEFAULT_FREQUENCY_HZ",
    "TABLE_FILENAME",
    "Band",
    "ItuMaterial",
    "ItuTable",
    "load_itu_table",
    "sionna_frequency_ghz",
    "table_rows",
]

DEFAULT_FREQUENCY_HZ: float = 3.5e9
"""Sionna's default scene frequency [Hz]; every material is evaluated there at load time."""

TABLE_FILENAME = "itu_p2040.toml"
"""Name of the default table file inside :func:`scenekit.resources.material_tables_dir`."""

_MAX_TABLE_BYTES = 1 << 20
_MIN_EDGE_GHZ = 1e-6  # keeps every edge a normal float32 value, far from under/overflow
_MAX_EDGE_GHZ = 1e6
_MAX_ULP_STEPS = 64

_GHZ_F32 = np.float32(1e9)
_INV_GHZ_F32 = np.float32(1e-9)  # == float32(1 / 1e9), the reciprocal Dr.Jit multiplies by
_F32_ZERO = np.float32(0.0)
_F32_INF = np.float32(np.inf)

_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_TOP_KEYS = ("version", "source", "materials")
_MATERIAL_KEYS = ("bands", "description", "display_color")
_BAND_KEYS = ("f_min_ghz", "f_max_ghz", "a", "b", "c", "d")


# -- Sionna's float32 arithmetic ------------------------------------------------------------


def _f_ghz_f32(frequency_hz: float, *, opaque: bool = False) -> np.float32:
    """``frequency_hz / 1e9`` [GHz] as Sionna computes it, as a float32 scalar."""
    with np.errstate(over="ignore", invalid="ignore"):
        f32 = np.float32(frequency_hz)
        return f32 * _INV_GHZ_F32 if opaque else f32 / _GHZ_F32


def sionna_frequency_ghz(frequency_hz: float, *, opaque: bool = False) -> float:
    """The frequency [GHz] that Sionna's ITU check sees for ``scene.frequency = frequency_hz`` [Hz].

    Sionna stores ``mi.Float(frequency_hz)`` (float32, round to nearest) and divides by ``1e9``. For a
    Python or NumPy number that ``mi.Float`` is a Dr.Jit literal and the division is
    constant-folded with correct float32 rounding (``opaque=False``, the usual case). If the
    frequency is an already evaluated (opaque) ``mi.Float``, Dr.Jit instead multiplies by
    ``float32(1e-9)``, which rounds differently at some edges (``opaque=True``).
    """
    return float(_f_ghz_f32(frequency_hz, opaque=opaque))


def _quotients(x: np.float32) -> tuple[np.float32, np.float32]:
    """Both of Dr.Jit's float32 versions of ``x / 1e9`` for a float32 frequency ``x`` [Hz]."""
    return x / _GHZ_F32, x * _INV_GHZ_F32


def _safe_interior_hz(lo_ghz: float, hi_ghz: float) -> tuple[float, float] | None:
    """Widest sub-range [Hz] of ``[lo_ghz, hi_ghz]`` that Sionna accepts on every path.

    Rounding is monotonic, so every float between the two results is accepted, whether
    Sionna divides (literal frequency) or multiplies by the reciprocal (opaque one). ``None``
    if nothing qualifies.
    """
    lo_edge, hi_edge = np.float32(lo_ghz), np.float32(hi_ghz)

    def low_ok(x: np.float32) -> bool:
        return bool(min(_quotients(x)) >= lo_edge)

    def high_ok(x: np.float32) -> bool:
        return bool(max(_quotients(x)) <= hi_edge)

    def walk(
        x: np.float32, ok: Callable[[np.float32], bool], inward: np.float32, outward: np.float32
    ) -> np.float32:
        for _ in range(_MAX_ULP_STEPS):
            if ok(x):
                break
            x = np.nextafter(x, inward)
        else:
            raise MaterialError(f"no float32-safe frequency near {lo_ghz:g}-{hi_ghz:g} GHz")
        for _ in range(_MAX_ULP_STEPS):
            step = np.nextafter(x, outward)
            if not ok(step):
                return x
            x = step
        raise MaterialError(f"no float32-safe edge near {lo_ghz:g}-{hi_ghz:g} GHz")

    lo = walk(np.float32(lo_ghz * 1e9), low_ok, _F32_INF, _F32_ZERO)
    hi = walk(np.float32(hi_ghz * 1e9), high_ok, _F32_ZERO, _F32_INF)
    # float32(edge) may lie just outside the nominal range; clamping keeps the promise, as
    # every float in between still rounds onto an accepted float32 value
    lo_hz, hi_hz = max(float(lo), lo_ghz * 1e9), min(float(hi), hi_ghz * 1e9)
    if lo_hz > hi_hz:
        return None
    return lo_hz, hi_hz


def _merge(ranges: Iterable[tuple[float, float]]) -> list[tuple[float, float]]:
    """Sorted union of closed ranges; touching or overlapping ones are joined."""
    merged: list[tuple[float, float]] = []
    for lo, hi in sorted(ranges):
        if merged and lo <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
        else:
            merged.append((lo, hi))
    return merged


def _intersect(
    left: list[tuple[float, float]], right: list[tuple[float, float]]
) -> list[tuple[float, float]]:
    """Intersection of two sorted lists of disjoint closed ranges."""
    out: list[tuple[float, float]] = []
    i = j = 0
    while i < len(left) and j < len(right):
        lo = max(left[i][0], right[j][0])
        hi = min(left[i][1], right[j][1])
        if lo <= hi:
            out.append((lo, hi))
        if left[i][1] < right[j][1]:
            i += 1
        else:
            j += 1
    return out


def _fmt_ghz(f_ghz: float) -> str:
    return f"{f_ghz:.10g}"


def _fmt_ranges_ghz(ranges: Iterable[tuple[float, float]], digits: int = 6) -> str:
    return ", ".join(f"{lo:.{digits}g}-{hi:.{digits}g} GHz" for lo, hi in ranges) or "none"


# -- the model ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Band:
    """One fit of a material: ``eps_r = a*f_GHz**b``, ``sigma = c*f_GHz**d`` [S/m].

    ``f_min_hz`` and ``f_max_hz`` [Hz] are inclusive; :meth:`contains` checks them with
    Sionna's float32 arithmetic, so an exact edge may be outside.
    """

    f_min_hz: float
    f_max_hz: float
    a: float
    b: float
    c: float
    d: float

    def __post_init__(self) -> None:
        values = (self.f_min_hz, self.f_max_hz, self.a, self.b, self.c, self.d)
        if not all(math.isfinite(v) for v in values):
            raise MaterialError(f"ITU band has a non-finite value: {values}")
        if not 0.0 < self.f_min_hz < self.f_max_hz:
            raise MaterialError(
                f"ITU band needs 0 < f_min_hz < f_max_hz, got {self.f_min_hz!r}..{self.f_max_hz!r}"
            )
        if self.a <= 0.0:
            raise MaterialError(f"ITU band needs a > 0 (eps_r = a*f**b), got a = {self.a!r}")
        if self.c < 0.0:
            raise MaterialError(f"ITU band needs c >= 0 (sigma = c*f**d), got c = {self.c!r}")

    @functools.cached_property
    def _edges_f32(self) -> tuple[np.float32, np.float32]:
        # Sionna compares against the GHz edges converted to float32
        return np.float32(self.f_min_hz / 1e9), np.float32(self.f_max_hz / 1e9)

    @property
    def f_min_ghz(self) -> float:
        """Lower edge [GHz]."""
        return self.f_min_hz / 1e9

    @property
    def f_max_ghz(self) -> float:
        """Upper edge [GHz]."""
        return self.f_max_hz / 1e9

    def _contains_f32(self, f_ghz32: np.float32) -> bool:
        lo, hi = self._edges_f32
        return bool(lo <= f_ghz32 <= hi)

    def contains(self, frequency_hz: float) -> bool:
        """Whether Sionna would use this band at ``frequency_hz`` [Hz] (inclusive, float32 like Sionna)."""
        return self._contains_f32(_f_ghz_f32(frequency_hz))

    def evaluate(self, frequency_hz: float) -> tuple[float, float]:
        """``(eps_r, sigma [S/m])`` at ``frequency_hz`` [Hz], from the float32 frequency Sionna uses.

        Does not check :meth:`contains`. Sionna's float32 ``pow`` (``exp2(y*log2(x))``) is off
        from this by about ``2**-24 * |exponent * log2(f_GHz)|`` relative: under 4e-6 for the
        built-in table, 1e-6 for most bands.
        """
        f_ghz = sionna_frequency_ghz(frequency_hz)
        if not (math.isfinite(f_ghz) and f_ghz > 0.0):
            raise FrequencyError(
                f"frequency must be a positive finite number [Hz], got {frequency_hz!r}"
            )
        return self.a * math.pow(f_ghz, self.b), self.c * math.pow(f_ghz, self.d)


@dataclass(frozen=True)
class ItuMaterial:
    """An ITU material: its name and its bands, in table order (the first match wins)."""

    name: str
    bands: tuple[Band, ...]
    description: str = ""
    display_color: tuple[float, float, float] | None = None
    """RGB in [0, 1] that Sionna uses for previews (None: Sionna has none, e.g. vacuum)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "bands", tuple(self.bands))
        if not self.name:
            raise MaterialError("ITU material needs a name")
        if not self.bands:
            raise MaterialError(f'ITU material "{self.name}" has no bands')

    def band_at(self, frequency_hz: float) -> Band | None:
        """The band Sionna uses at ``frequency_hz`` [Hz]: the first match in table order, or None."""
        f_ghz32 = _f_ghz_f32(frequency_hz)
        for band in self.bands:
            if band._contains_f32(f_ghz32):
                return band
        return None

    def is_defined_at(self, frequency_hz: float) -> bool:
        """Whether Sionna accepts ``scene.frequency = frequency_hz`` [Hz] for this material."""
        return self.band_at(frequency_hz) is not None

    def properties_at(self, frequency_hz: float) -> tuple[float, float]:
        """``(eps_r, sigma [S/m])`` at ``frequency_hz`` [Hz]; FrequencyError where Sionna would raise."""
        if not (math.isfinite(frequency_hz) and frequency_hz > 0.0):
            raise FrequencyError(
                f"frequency must be a positive finite number [Hz], got {frequency_hz!r}"
            )
        band = self.band_at(frequency_hz)
        if band is not None:
            return band.evaluate(frequency_hz)
        message = (
            f'ITU material "{self.name}" is not defined at {_fmt_ghz(frequency_hz / 1e9)} GHz '
            f"(valid bands: {self.describe_bands()})"
        )
        if any(b.f_min_hz <= frequency_hz <= b.f_max_hz for b in self.bands):
            safe = _fmt_ranges_ghz(
                ((lo / 1e9, hi / 1e9) for lo, hi in self.safe_frequency_ranges_hz()), digits=9
            )
            hint = (
                f"Sionna computes in float32, where this is {sionna_frequency_ghz(frequency_hz):.9g} GHz, "
                f"just past a band edge; stay slightly inside, e.g. within {safe}"
            )
        else:
            hint = "pick a frequency inside a valid band, or give the object a custom RadioMaterial"
        raise FrequencyError(message, hint=hint)

    def ranges_ghz(self) -> list[tuple[float, float]]:
        """Nominal ranges [GHz] where some band applies, touching/overlapping bands merged."""
        return _merge((b.f_min_ghz, b.f_max_ghz) for b in self.bands)

    def describe_bands(self) -> str:
        """The merged ranges for humans, e.g. ``"1-100 GHz, 110-330 GHz"``."""
        return _fmt_ranges_ghz(self.ranges_ghz())

    def safe_frequency_ranges_hz(self) -> list[tuple[float, float]]:
        """Merged ranges [Hz], each shrunk to the float32-safe interior.

        Every frequency in a returned range (ends included) is accepted by Sionna, whether it
        divides in float32 (frequency given as a number) or multiplies by ``float32(1e-9)``
        (frequency given as an evaluated ``mi.Float``).
        """
        out = []
        for lo, hi in self.ranges_ghz():
            safe = _safe_interior_hz(lo, hi)
            if safe is not None:
                out.append(safe)
        return out


@dataclass(frozen=True)
class ItuTable:
    """The whole table: a version tag, where it comes from, and the materials in table order."""

    version: str
    source: str
    materials: Mapping[str, ItuMaterial] = field(hash=False)

    def __post_init__(self) -> None:
        for key, material in self.materials.items():
            if key != material.name:
                raise MaterialError(f'ITU table key "{key}" holds material "{material.name}"')
        object.__setattr__(self, "materials", MappingProxyType(dict(self.materials)))

    def names(self) -> list[str]:
        """Material names, in table order."""
        return list(self.materials)

    def __contains__(self, name: object) -> bool:
        return isinstance(name, str) and name in self.materials

    def get(self, name: str) -> ItuMaterial:
        """The material called ``name``; MaterialError with a did-you-mean if unknown."""
        if isinstance(name, str) and name in self.materials:
            return self.materials[name]
        message = f'unknown ITU material "{name}"'
        guess = self.suggest(name) if isinstance(name, str) else None
        if guess is not None:
            message += f'; did you mean "{guess}"?'
        raise MaterialError(message, hint=f"valid ITU materials: {', '.join(self.names())}")

    def suggest(self, name: str) -> str | None:
        """The closest valid name (case, spaces, hyphens and ``itu_`` prefixes ignored), or None."""
        key = name.strip().lower().replace("-", "_").replace(" ", "_")
        for prefix in ("mat_itu_", "itu_"):
            if key.startswith(prefix) and key != prefix:
                key = key[len(prefix) :]
                break
        if key in self.materials:
            return key
        matches = difflib.get_close_matches(key, self.names(), n=1, cutoff=0.6)
        return matches[0] if matches else None

    def valid_at(self, frequency_hz: float) -> list[str]:
        """Names of the materials defined at ``frequency_hz`` [Hz], in table order."""
        return [name for name, mat in self.materials.items() if mat.is_defined_at(frequency_hz)]

    def undefined_at(self, names: Iterable[str], frequency_hz: float) -> list[str]:
        """Those of ``names`` (deduplicated, in order) not defined at ``frequency_hz`` [Hz].

        Unknown names raise MaterialError.
        """
        unique = list(dict.fromkeys(names))
        return [name for name in unique if not self.get(name).is_defined_at(frequency_hz)]

    def common_ranges_hz(
        self, names: Iterable[str], *, safe: bool = False
    ) -> list[tuple[float, float]]:
        """Ranges [Hz] where all of ``names`` are defined (the intersection of their unions).

        Nominal table edges by default, e.g. ``[(1e9, 40e9), (110e9, 330e9)]`` for the
        materials of ``simple_street_canyon``; with ``safe=True`` each range is shrunk to its
        float32-safe interior (see :meth:`ItuMaterial.safe_frequency_ranges_hz`). No names:
        ``[(0.0, inf)]``. Unknown names raise MaterialError.
        """
        unique = list(dict.fromkeys(names))
        if not unique:
            return [(0.0, math.inf)]
        ranges = self.get(unique[0]).ranges_ghz()
        for name in unique[1:]:
            ranges = _intersect(ranges, self.get(name).ranges_ghz())
        if not safe:
            return [(lo * 1e9, hi * 1e9) for lo, hi in ranges]
        out = []
        for lo, hi in ranges:
            interior = _safe_interior_hz(lo, hi)
            if interior is not None:
                out.append(interior)
        return out


def table_rows(table: ItuTable, frequency_hz: float | None = None) -> list[dict[str, object]]:
    """One row a material, in table order, for ``scenekit materials table``: ``material`` and
    ``bands`` (merged valid ranges for humans) and, with ``frequency_hz`` [Hz], ``defined``
    (whether Sionna accepts it there), ``relative_permittivity`` and ``conductivity_s_per_m``
    [S/m] (both None where the ITU fit has no band)."""
    rows: list[dict[str, object]] = []
    for name in table.names():
        mat = table.get(name)
        row: dict[str, object] = {"material": name, "bands": mat.describe_bands()}
        if frequency_hz is not None:
            band = mat.band_at(frequency_hz)
            if band is None:
                row.update(defined=False, relative_permittivity=None, conductivity_s_per_m=None)
            else:
                eps, sigma = band.evaluate(frequency_hz)
                row.update(defined=True, relative_permittivity=eps, conductivity_s_per_m=sigma)
        rows.append(row)
    return rows


# -- loading --------------------------------------------------------------------------------


def load_itu_table(path: Path | None = None) -> ItuTable:
    """Load the ITU table from ``path`` (default: the packaged ``itu_p2040.toml``, cached).

    A missing, malformed or unsafe file raises MaterialError naming the file and the key.
    """
    if path is None:
        return _load_default()
    return _load(Path(path))


@functools.lru_cache(maxsize=1)
def _load_default() -> ItuTable:
    return _load(material_tables_dir() / TABLE_FILENAME)


def _load(path: Path) -> ItuTable:
    data = load_toml(path, "ITU table file", MaterialError, _MAX_TABLE_BYTES)
    return _parse_table(data, path)


def _fail(path: Path, key: str, problem: str, hint: str | None = None) -> MaterialError:
    return MaterialError(f"invalid ITU table: {key}: {problem}", path=path, hint=hint)


def _check_keys(
    path: Path,
    key: str,
    table: Mapping[str, Any],
    allowed: tuple[str, ...],
    required: Iterable[str],
) -> None:
    for name in table:
        if name not in allowed:
            raise _fail(
                path,
                f"{key}.{name}" if key else name,
                "unknown key",
                hint=f"allowed keys: {', '.join(allowed)}",
            )
    for name in required:
        if name not in table:
            raise _fail(path, f"{key}.{name}" if key else name, "missing")


def _string(path: Path, key: str, value: Any, *, allow_empty: bool = False) -> str:
    if not isinstance(value, str) or (not allow_empty and not value.strip()):
        raise _fail(path, key, f"must be a non-empty string, got {value!r}")
    return value


def _number(path: Path, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(path, key, f"must be a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise _fail(path, key, f"must be finite, got {value!r}")
    return number


def _parse_band(path: Path, key: str, raw: Any) -> Band:
    if not isinstance(raw, dict):
        raise _fail(path, key, "must be a table with keys " + ", ".join(_BAND_KEYS))
    _check_keys(path, key, raw, _BAND_KEYS, _BAND_KEYS)
    v = {name: _number(path, f"{key}.{name}", raw[name]) for name in _BAND_KEYS}
    for edge in ("f_min_ghz", "f_max_ghz"):
        if not _MIN_EDGE_GHZ <= v[edge] <= _MAX_EDGE_GHZ:
            raise _fail(
                path, f"{key}.{edge}", f"must lie in [{_MIN_EDGE_GHZ:g}, {_MAX_EDGE_GHZ:g}] GHz"
            )
    if not v["f_min_ghz"] < v["f_max_ghz"]:
        raise _fail(
            path, key, f"f_min_ghz ({v['f_min_ghz']:g}) must be < f_max_ghz ({v['f_max_ghz']:g})"
        )
    if v["a"] <= 0.0:
        raise _fail(path, f"{key}.a", f"must be > 0 (eps_r = a*f**b), got {v['a']!r}")
    if v["c"] < 0.0:
        raise _fail(path, f"{key}.c", f"must be >= 0 (sigma = c*f**d), got {v['c']!r}")
    try:
        return Band(
            f_min_hz=v["f_min_ghz"] * 1e9,
            f_max_hz=v["f_max_ghz"] * 1e9,
            a=v["a"],
            b=v["b"],
            c=v["c"],
            d=v["d"],
        )
    except MaterialError as exc:
        raise _fail(path, key, exc.message) from None


def _parse_material(path: Path, name: str, raw: Any) -> ItuMaterial:
    key = f"materials.{name}"
    if not _NAME_RE.match(name):
        raise _fail(path, key, "material names must be letters, digits and underscores")
    if not isinstance(raw, dict):
        raise _fail(path, key, "must be a table")
    _check_keys(path, key, raw, _MATERIAL_KEYS, ("bands",))
    bands_raw = raw["bands"]
    if not isinstance(bands_raw, list) or not bands_raw:
        raise _fail(path, f"{key}.bands", "must be a non-empty array of bands")
    bands = tuple(_parse_band(path, f"{key}.bands[{i}]", b) for i, b in enumerate(bands_raw))
    description = _string(path, f"{key}.description", raw.get("description", ""), allow_empty=True)
    color: tuple[float, float, float] | None = None
    if "display_color" in raw:
        ckey = f"{key}.display_color"
        rgb = raw["display_color"]
        if not isinstance(rgb, list) or len(rgb) != 3:
            raise _fail(path, ckey, f"must be [r, g, b], got {rgb!r}")
        r, g, b = (_number(path, ckey, x) for x in rgb)
        if not all(0.0 <= x <= 1.0 for x in (r, g, b)):
            raise _fail(path, ckey, f"components must lie in [0, 1], got {rgb!r}")
        color = (r, g, b)
    return ItuMaterial(name=name, bands=bands, description=description, display_color=color)


def _parse_table(data: Mapping[str, Any], path: Path) -> ItuTable:
    _check_keys(path, "", data, _TOP_KEYS, _TOP_KEYS)
    version = _string(path, "version", data["version"])
    source = _string(path, "source", data["source"])
    materials_raw = data["materials"]
    if not isinstance(materials_raw, dict) or not materials_raw:
        raise _fail(path, "materials", "must be a non-empty table of materials")
    materials = {name: _parse_material(path, name, raw) for name, raw in materials_raw.items()}
    return ItuTable(version=version, source=source, materials=materials)
