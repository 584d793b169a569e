"""Fuzz the scan-bundle reader: ``bundle.toml`` contents, the CSV files and NPZ/KITTI scans.

``read_bundle`` and ``Bundle.scan`` must end in a bundle / a scan or a one-line
:class:`~scenekit.errors.ScenekitError` (a ``BundleError``), never another exception.
"""

from __future__ import annotations

import io
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from scenekit.scan.bundle import Bundle, read_bundle

from .support import budget, outcome, toml_text

SAMPLE = Path(__file__).resolve().parents[2] / "samples" / "sim_office_bundle"

KNOWN_CRASHES: frozenset[tuple[str, str]] = frozenset()
"""Crashes of the bundle reader still open: (exception type, innermost scenekit function).
The five the fuzzer found (extrinsics not tables or overflowing, string arrays in an NPZ, a
file name longer than the OS allows) are fixed; :func:`test_known_crashes` keeps them."""

SCALARS: st.SearchStrategy[Any] = st.one_of(
    st.integers(-(2**70), 2**70),
    st.sampled_from([10**400, -(10**400)]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.booleans(),
    st.sampled_from(["scenekit-scan-bundle", "m", "mm", "spinning_lidar", "airborne", 1, 2]),
)
VALUES: st.SearchStrategy[Any] = st.recursive(
    SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)
EXTRINSICS = st.dictionaries(
    st.sampled_from(["translation", "rotation_xyzw", "other"]),
    st.one_of(st.lists(SCALARS, max_size=5), SCALARS),
    max_size=3,
)


@st.composite
def bundle_toml(draw: st.DrawFn) -> str:
    """The sample's bundle.toml with keys replaced, dropped or added (or raw garbage)."""
    doc: dict[str, Any] = {
        "format": "scenekit-scan-bundle",
        "version": 1,
        "units": "m",
        "capture": "spinning_lidar",
        "extrinsics": {
            "lidar": {"translation": [0.1, 0.0, 0.45], "rotation_xyzw": [0.0, 0.0, 0.0, 1.0]},
            "imu": {"translation": [0.0, 0.0, 0.0], "rotation_xyzw": [0.0, 0.0, 0.0, 1.0]},
        },
    }
    for _ in range(draw(st.integers(0, 3))):
        key = draw(st.sampled_from(["format", "version", "units", "capture", "extrinsics", "x"]))
        if draw(st.integers(0, 4)) == 0:
            doc.pop(key, None)
        elif key == "extrinsics":
            doc[key] = draw(
                st.one_of(
                    st.dictionaries(
                        st.sampled_from(["lidar", "imu"]), st.one_of(EXTRINSICS, SCALARS)
                    ),
                    VALUES,
                )
            )
        else:
            doc[key] = draw(VALUES)
    text = toml_text(doc)
    if draw(st.integers(0, 9)) == 0:
        cut = draw(st.integers(0, len(text)))
        text = text[:cut] + draw(st.text(max_size=10)) + text[cut:]
    return text


CELLS = st.one_of(
    st.integers(-3, 20).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["", "x", "1e999", "nan", "-0", "0.5", "scans/000000.npz", '"1,2"']),
    st.text(max_size=6),
)


@st.composite
def csv_text(draw: st.DrawFn, header: list[str], files: bool = False) -> str:
    """A CSV with the right header (mostly) and rows of increasing or random numbers."""
    cols = list(header)
    if draw(st.integers(0, 6)) == 0:
        cols = draw(st.permutations(cols))[: draw(st.integers(0, len(cols)))]
    lines = [",".join(cols)]
    for i in range(draw(st.integers(0, 5))):
        if draw(st.integers(0, 3)):
            row = [str(i), str(1.0 + i * 0.5), *["0"] * (len(cols) - 2)]
            if files and len(row) > 2:
                row[2] = draw(
                    st.sampled_from(
                        [
                            "scans/000000.npz",
                            "scans/000001.npz",
                            "scans/s.bin",
                            "scans/s.ply",
                            "../x.npz",
                            "/etc/x.npz",
                            "scans/none.npz",
                            "scans/s.txt",
                            "scans",
                        ]
                    )
                )
            if len(cols) == 8 and draw(st.booleans()):  # a pose: qw = 1
                row[-1] = "1"
        else:
            row = draw(st.lists(CELLS, max_size=len(cols) + 2))
        lines.append(",".join(row))
    text = "\n".join(lines) + "\n"
    if draw(st.integers(0, 12)) == 0:
        text = text.replace(",", draw(st.sampled_from(["\x00", "\r", '"', ";"])), 1)
    return text


@st.composite
def npz_bytes(draw: st.DrawFn) -> bytes:
    """An NPZ of random arrays (shapes, dtypes, names), maybe corrupted, or random bytes."""
    if draw(st.integers(0, 6)) == 0:
        return draw(st.binary(max_size=200))
    arrays: dict[str, np.ndarray[Any, Any]] = {}
    for name in draw(st.lists(st.sampled_from(["points", "intensity", "time", "x"]), max_size=4)):
        shape = draw(st.sampled_from([(0, 3), (4, 3), (4,), (4, 2), (2, 2, 3), (), (5, 3), (4, 1)]))
        dtype = draw(st.sampled_from(["<f4", "<f8", "<f2", "<i4", "u1", "?", "<c8", "U3", "V4"]))
        size = int(np.prod(shape)) if shape else 1
        raw = draw(
            st.binary(
                min_size=size * np.dtype(dtype).itemsize, max_size=size * np.dtype(dtype).itemsize
            )
        )
        arrays[name] = (
            np.frombuffer(raw, dtype).reshape(shape) if shape else np.frombuffer(raw, dtype)[0]
        )
    buf = io.BytesIO()
    if draw(st.booleans()):
        np.savez_compressed(buf, **arrays)  # type: ignore[arg-type]
    else:
        np.savez(buf, **arrays)  # type: ignore[arg-type]
    data = bytearray(buf.getvalue())
    for _ in range(draw(st.integers(0, 2))):
        op = draw(st.sampled_from(["flip", "truncate"]))
        at = draw(st.integers(0, max(len(data) - 1, 0)))
        if op == "flip" and data:
            data[at] ^= 0xFF
        else:
            del data[at:]
    return bytes(data)


def _read_all(root: Path) -> Bundle:
    bundle = read_bundle(root)
    for i in range(len(bundle.scans)):
        bundle.scan(i)
    return bundle


@pytest.fixture(scope="module")
def work_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A scratch folder for the bundles (rewritten by every input)."""
    return tmp_path_factory.mktemp("fuzz-bundle")


def _write(root: Path, files: dict[str, str | bytes | None]) -> Path:
    if root.exists():
        shutil.rmtree(root)
    (root / "scans").mkdir(parents=True)
    for name, content in files.items():
        if content is None:
            continue
        path = root / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_bytes(content.encode("utf-8", "surrogatepass"))
    return root


@given(
    toml=bundle_toml(),
    scans=csv_text(["index", "timestamp", "file"], files=True),
    odometry=st.one_of(st.none(), csv_text(["timestamp", "x", "y", "z", "qx", "qy", "qz", "qw"])),
    imu=st.one_of(st.none(), csv_text(["timestamp", "wx", "wy", "wz", "ax", "ay", "az"])),
    cloud0=npz_bytes(),
    cloud1=npz_bytes(),
    kitti=st.binary(max_size=64),
)
@budget(0.8)
@example(
    toml='format = "scenekit-scan-bundle"\nversion = 1\nextrinsics = 1\n',
    scans="index,timestamp,file\n0,1,scans/000000.npz\n",
    odometry=None,
    imu=None,
    cloud0=b"",
    cloud1=b"",
    kitti=b"",
)
def test_bundle(
    toml: str,
    scans: str,
    odometry: str | None,
    imu: str | None,
    cloud0: bytes,
    cloud1: bytes,
    kitti: bytes,
    work_dir: Path,
) -> None:
    """A whole bundle folder from generated parts."""
    root = _write(
        work_dir / "bundle",
        {
            "bundle.toml": toml,
            "scans.csv": scans,
            "odometry.csv": odometry,
            "imu.csv": imu,
            "scans/000000.npz": cloud0,
            "scans/000001.npz": cloud1,
            "scans/s.bin": kitti,
            "scans/s.ply": kitti,
        },
    )
    outcome("scan.bundle.read_bundle", lambda: _read_all(root), known=KNOWN_CRASHES)


@given(
    cut=st.integers(0, 3000),
    flip=st.integers(0, 3000),
    file=st.sampled_from(
        ["bundle.toml", "scans.csv", "odometry.csv", "imu.csv", "scans/000000.npz"]
    ),
)
@budget(0.2)
def test_sample_bundle_mutated(cut: int, flip: int, file: str, work_dir: Path) -> None:
    """The bundled sample with one file truncated and one byte flipped."""
    root = work_dir / "sample"
    if root.exists():
        shutil.rmtree(root)
    shutil.copytree(SAMPLE, root, ignore=shutil.ignore_patterns("ground_truth"))
    for extra in sorted((root / "scans").iterdir())[2:]:
        extra.unlink()
    (root / "scans.csv").write_text("".join((root / "scans.csv").read_text().splitlines(True)[:3]))
    data = bytearray((root / file).read_bytes())
    if file.endswith(".npz"):
        cut, flip = cut * 50, flip * 50
    del data[cut:]
    if data and flip < len(data):
        data[flip] ^= 0x20
    (root / file).write_bytes(bytes(data))
    outcome("scan.bundle.read_bundle", lambda: _read_all(root), known=KNOWN_CRASHES)


_GOOD_TOML = 'format = "scenekit-scan-bundle"\nversion = 1\n'
_ONE_SCAN = "index,timestamp,file\n0,1,scans/000000.npz\n"


def _npz(**arrays: Any) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


KNOWN_REPRODUCERS: dict[str, dict[str, str | bytes | None]] = {
    "extrinsics is not a table (AttributeError)": {"bundle.toml": _GOOD_TOML + "extrinsics = 1\n"},
    "extrinsics.lidar is not a table (AttributeError)": {
        "bundle.toml": _GOOD_TOML + "extrinsics = {lidar = 1}\n"
    },
    "an extrinsics number too large for a float (OverflowError)": {
        "bundle.toml": _GOOD_TOML + f"extrinsics.lidar.translation = [{10**400}, 0, 0]\n"
    },
    "string points in an NPZ (ValueError)": {
        "scans/000000.npz": _npz(points=np.array([["a"] * 3]))
    },
    "string intensity in an NPZ (ValueError)": {
        "scans/000000.npz": _npz(points=np.ones((2, 3)), intensity=np.array(["x", "y"]))
    },
    "a scan file name longer than the OS allows (OSError ENAMETOOLONG)": {
        "scans.csv": f"index,timestamp,file\n0,1,scans/{'a' * 300}.npz\n"
    },
}


@pytest.mark.parametrize("case", sorted(KNOWN_REPRODUCERS))
def test_known_crashes(case: str, tmp_path: Path) -> None:
    """Each crash the fuzzer found is now a one-line BundleError."""
    files: dict[str, str | bytes | None] = {
        "bundle.toml": _GOOD_TOML,
        "scans.csv": _ONE_SCAN,
        "scans/000000.npz": _npz(points=np.ones((2, 3))),
    }
    files.update(KNOWN_REPRODUCERS[case])
    root = _write(tmp_path / "bundle", files)
    outcome("scan.bundle.read_bundle (known crashes)", lambda: _read_all(root))
