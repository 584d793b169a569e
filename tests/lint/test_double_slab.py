"""SK411 wall-crossed-twice: a wall modelled as a closed solid whose faces each carry the
whole thickness.

Sionna RT applies a material's ``thickness`` as a slab at every surface a ray crosses, so a
closed box ``d`` thick with ``thickness = d`` attenuates like ``2 d``. The geometry tests run
on PLY meshes written here and on Mitsuba ``cube`` / ``rectangle`` primitives (the rule
fixtures); the last two tests run the rule on Sionna's own example scenes and check the
physics the rule warns about in real Sionna RT.
"""

from __future__ import annotations

import cmath
import importlib.util
import json
import math
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from scenekit.cli.main import app
from scenekit.lint import slabs
from scenekit.lint.engine import FileResult, explain, lint_file
from scenekit.lint.runconfig import CliOverrides

from .helpers import run_settings, write_ply

HAS_SIONNA = importlib.util.find_spec("sionna") is not None
ENV = {"NO_COLOR": "1", "TERMINAL_WIDTH": "200", "GITHUB_ACTIONS": ""}

MATERIAL = """    <bsdf type="itu-radio-material" id="{id}">
        <string name="type" value="concrete"/>
        <float name="thickness" value="{d}"/>
    </bsdf>
"""
SHAPE = """    <shape type="ply" id="mesh-{name}">
        <string name="filename" value="meshes/{name}.ply"/>
{extra}        <ref id="{mat}" name="bsdf"/>
    </shape>
"""


def box(lo: list[float], hi: list[float]) -> tuple[np.ndarray, list[list[int]]]:
    """A closed box from ``lo`` to ``hi`` [m], 12 outward-wound triangles."""
    v, f = slabs.CUBE
    lo_a, hi_a = np.asarray(lo, float), np.asarray(hi, float)
    return (v + 1) / 2 * (hi_a - lo_a) + lo_a, f.tolist()


def quad(x: float, flip: bool = False, size: float = 2.0) -> tuple[np.ndarray, list[list[int]]]:
    """A single 2-triangle sheet in the plane x = ``x``, normal +x (or -x when ``flip``)."""
    v = [[x, -size, 0], [x, size, 0], [x, size, 2 * size], [x, -size, 2 * size]]
    f = [[0, 1, 2], [0, 2, 3]]
    return np.asarray(v, float), [t[::-1] for t in f] if flip else f


def scene(
    tmp: Path,
    meshes: dict[str, tuple[np.ndarray, list[list[int]]]],
    mats: dict[str, float | None] | None = None,
    uses: dict[str, str] | None = None,
    extra: dict[str, str] | None = None,
) -> Path:
    """Write ``scene.xml`` with one PLY shape per mesh; ``uses`` maps shape -> material id.

    Each call writes a new folder: the mesh cache keys on path, mtime and size, and a mesh
    rewritten with the same size within one timestamp tick would be read from the cache.
    """
    tmp = tmp / f"case{sum(1 for _ in tmp.iterdir())}"
    (tmp / "meshes").mkdir(parents=True)
    mats = mats if mats is not None else {"concrete": 0.2}
    parts = ['<scene version="2.1.0">\n']
    for mid, d in mats.items():
        text = MATERIAL.format(id=mid, d=d)
        if d is None:
            text = "\n".join(line for line in text.splitlines() if "thickness" not in line) + "\n"
        parts.append(text)
    for name, (v, f) in meshes.items():
        write_ply(tmp / "meshes" / f"{name}.ply", v, f)
        mat = (uses or {}).get(name, next(iter(mats)))
        parts.append(SHAPE.format(name=name, mat=mat, extra=(extra or {}).get(name, "")))
    parts.append("</scene>\n")
    path = tmp / "scene.xml"
    path.write_text("".join(parts))
    return path


def lint(path: Path, **cli: Any) -> FileResult:
    result = lint_file(path, run_settings(CliOverrides(**cli)))
    assert result is not None
    return result


def sk411(path: Path, **cli: Any) -> list[str]:
    return [f.message for f in lint(path, **cli).findings if f.code == "SK411"]


# -- geometry ------------------------------------------------------------------------------


def test_closed_box_with_full_thickness_is_a_finding(tmp_path: Path) -> None:
    path = scene(tmp_path, {"wall": box([0, -2, 0], [0.2, 2, 3])})
    result = lint(path)
    assert [f.code for f in result.findings] == ["SK411"]
    f = result.findings[0]
    assert f.message.startswith(
        "wall crossed twice: transmission counts 2 x thickness "
        "(faces 0.20 m apart, thickness 0.20 m)"
    )
    assert '"mesh-wall"' in f.message and '"concrete"' in f.message
    text = path.read_text().splitlines()
    assert 'id="mesh-wall"' in text[f.start.line - 1]  # reported at the shape


def test_closed_box_with_half_thickness_is_clean(tmp_path: Path) -> None:
    path = scene(tmp_path, {"wall": box([0, -2, 0], [0.2, 2, 3])}, {"concrete": 0.1})
    assert lint(path).findings == []


def test_single_quad_is_clean(tmp_path: Path) -> None:
    path = scene(tmp_path, {"wall": quad(0.1)})
    assert lint(path).findings == []


def test_two_separate_sheets_facing_each_other(tmp_path: Path) -> None:
    path = scene(tmp_path, {"front": quad(0.0), "back": quad(0.2, flip=True)})
    (msg,) = sk411(path)
    assert "faces 0.20 m apart, thickness 0.20 m" in msg
    assert '"mesh-front" and "mesh-back"' in msg
    # back to back (the two outer faces of a wall, exported as two objects) is the same trap
    path = scene(tmp_path, {"front": quad(0.0, flip=True), "back": quad(0.2)})
    assert len(sk411(path)) == 1
    # apart by twice the thickness: each sheet is half the wall, nothing to report
    path = scene(tmp_path, {"front": quad(0.0), "back": quad(0.4, flip=True)})
    assert sk411(path) == []


def test_two_solids_a_thickness_apart_are_two_walls(tmp_path: Path) -> None:
    """Solids whose faces are d apart (buildings, cavity walls): each face is a wall of its own."""
    meshes = {"a": box([-10, 0, 0], [0, 10, 10]), "b": box([0.2, 0, 0], [10.2, 10, 10])}
    assert sk411(scene(tmp_path, meshes)) == []
    # a cavity wall: two 0.2 m leaves fixed with half the thickness, 0.1 m apart
    meshes = {"a": box([0, -2, 0], [0.2, 2, 3]), "b": box([0.3, -2, 0], [0.5, 2, 3])}
    assert sk411(scene(tmp_path, meshes, {"concrete": 0.1})) == []
    # the two buildings merged into one mesh: their facades look at each other across the gap
    (va, fa), (vb, fb) = box([-10, 0, 0], [0, 10, 10]), box([0.2, 0, 0], [10.2, 10, 10])
    merged = (np.vstack([va, vb]), fa + [[i + len(va) for i in t] for t in fb])
    assert sk411(scene(tmp_path, {"block": merged})) == []


def test_tolerance_and_orientation(tmp_path: Path) -> None:
    for depth, found in ((0.16, True), (0.2, True), (0.24, True), (0.28, False), (0.4, False)):
        path = scene(tmp_path, {"wall": box([0, -2, 0], [depth, 2, 3])})
        assert bool(sk411(path)) is found, depth
    v, f = box([0, -2, 0], [0.2, 2, 3])
    inside_out = (v, [t[::-1] for t in f])  # winding (flip_normals) does not matter to Sionna
    assert len(sk411(scene(tmp_path, {"wall": inside_out}))) == 1
    flip = '        <boolean name="flip_normals" value="true"/>\n'
    assert len(sk411(scene(tmp_path, {"wall": (v, f)}, extra={"wall": flip}))) == 1
    floor = box([-5, -5, -0.25], [5, 5, 0])  # a floor slab: horizontal faces
    assert len(sk411(scene(tmp_path, {"floor": floor}, {"concrete": 0.25}))) == 1


def test_rotated_far_from_the_origin_and_to_world(tmp_path: Path) -> None:
    v, f = box([-0.1, -2, 0], [0.1, 2, 3])
    a = math.radians(37)
    rot = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    moved = v @ rot.T + [2000.0, -1500.0, 30.0]
    assert len(sk411(scene(tmp_path, {"wall": (moved, f)}))) == 1
    # the same placement as a to_world transform of the unrotated mesh
    transform = (
        '        <transform name="to_world">\n'
        '            <rotate z="1" angle="37"/>\n'
        '            <translate x="2000" y="-1500" z="30"/>\n'
        "        </transform>\n"
    )
    path = scene(tmp_path, {"wall": (v, f)}, extra={"wall": transform})
    assert len(sk411(path)) == 1
    # a scale that makes the box 0.4 m thick: no longer the trap
    path = scene(
        tmp_path,
        {"wall": (v, f)},
        extra={"wall": transform.replace('<rotate z="1" angle="37"/>', '<scale x="2"/>')},
    )
    assert sk411(path) == []


def test_transforms_the_linter_cannot_or_need_not_read(tmp_path: Path) -> None:
    v, f = box([-0.1, -2, 0], [0.1, 2, 3])

    def with_transform(ops: str, defaults: str = "") -> Path:
        extra = f'        <transform name="to_world">{ops}</transform>\n'
        path = scene(tmp_path, {"wall": (v, f)}, extra={"wall": extra})
        text = path.read_text().replace(
            '<scene version="2.1.0">\n', f'<scene version="2.1.0">\n{defaults}'
        )
        path.write_text(text)
        return path

    matrix = '<matrix value="0 -1 0 5  1 0 0 0  0 0 1 0  0 0 0 1"/>'  # 90 deg about z, moved
    assert len(sk411(with_transform(matrix))) == 1
    lookat = '<lookat origin="0, 0, 0" target="0, 0, 1" up="0, 1, 0"/>'
    assert len(sk411(with_transform(lookat))) == 1
    param = '<scale x="$s"/>'
    assert len(sk411(with_transform(param, '    <default name="s" value="1"/>\n'))) == 1
    assert sk411(with_transform(param, '    <default name="s" value="2"/>\n')) == []
    assert [f.code for f in lint(with_transform(param)).findings] == ["SK007"]  # unresolved
    assert sk411(with_transform('<scale value="0"/>')) == []  # flattened: no faces left
    assert sk411(with_transform('<shear value="1"/>')) == []  # not a Mitsuba transform


def test_one_finding_per_wall_in_a_storey(tmp_path: Path) -> None:
    """30 box walls in a row (0.2 m apart from each other) and 30 single quads: 30 findings."""
    meshes = {f"w{i}": box([i * 0.4, 0, 0], [i * 0.4 + 0.2, 3, 3]) for i in range(30)}
    meshes |= {f"q{i}": quad(100.0 + i * 0.5) for i in range(30)}
    found = lint(scene(tmp_path, meshes)).findings
    assert len(found) == 30 and all("the opposite faces of" in f.message for f in found)


def test_needs_mesh_bodies(tmp_path: Path) -> None:
    path = scene(tmp_path, {"wall": box([0, -2, 0], [0.2, 2, 3])})
    assert sk411(path, check_mesh_data=False) == []
    assert sk411(path, ignore=["SK411"]) == []


def test_planes_are_clusters_not_triangles() -> None:
    """A finely tessellated wall is still 6 planes; the pair search sees planes only."""
    n = 40
    grid = np.stack(np.meshgrid(np.linspace(0, 4, n), np.linspace(0, 3, n)), -1).reshape(-1, 2)
    tris = []
    for r in range(n - 1):
        for c in range(n - 1):
            i = r * n + c
            tris += [[i, i + 1, i + n + 1], [i, i + n + 1, i + n]]
    faces = []
    for x, flip in ((0.0, True), (0.2, False)):
        verts = np.column_stack([np.full(len(grid), x), grid])
        faces.append((verts, [t[::-1] for t in tris] if flip else tris))
    planes = slabs.batch_planes(faces)
    assert [len(p) for p in planes] == [1, 1]
    both = np.concatenate(planes)
    assert abs(both[:, slabs.AREA].sum() - 24.0) < 1e-9
    (pair,) = slabs.find_pairs(planes, [0.2, 0.2])
    assert (pair.a, pair.b) == (0, 1) and abs(pair.separation - 0.2) < 1e-9


def test_transformed_planes_match_planes_of_transformed_vertices() -> None:
    v, f = box([-0.1, -2, 0], [0.1, 2, 3])
    (local,) = slabs.batch_planes([(v, f)])
    a = math.radians(30)
    rot = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    for lin in (np.diag([2.0, 1.0, 0.5]), rot, -np.eye(3), rot @ np.diag([1, 3, 1])):
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = lin, [12.0, -7.0, 3.0]
        (direct,) = slabs.batch_planes([(v @ lin.T + m[:3, 3], f)])
        moved = slabs.transform(local, m)
        order_d = np.lexsort((direct[:, slabs.OFFSET], direct[:, slabs.KEY]))
        order_m = np.lexsort((moved[:, slabs.OFFSET], moved[:, slabs.KEY]))
        d, t = direct[order_d], moved[order_m]
        assert np.allclose(d[:, :10], t[:, :10], atol=1e-9)  # key side normal offset ...
        assert (t[:, 10] <= d[:, 10] + 1e-9).all() and (t[:, 11] >= d[:, 11] - 1e-9).all()


# -- the unsafe fix ------------------------------------------------------------------------


def test_fix_is_unsafe_and_opt_in(tmp_path: Path) -> None:
    path = scene(tmp_path, {"wall": box([0, -2, 0], [0.2, 2, 3])})
    before = path.read_bytes()
    (f,) = lint(path).findings
    assert f.fix is None and f.hidden_fix  # not offered by default
    result = lint_file(path, run_settings(), fix=True)
    assert result is not None and not result.changed and path.read_bytes() == before
    run = run_settings(CliOverrides(unsafe_fixes=True))
    (f,) = lint(path, unsafe_fixes=True).findings
    assert f.fix is not None and f.fix.applicability == "unsafe"
    assert "0.2 m -> 0.1 m" in f.fix.description
    result = lint_file(path, run, fix=True)
    assert result is not None and result.changed and result.fixed == 1 and result.findings == []
    after = path.read_bytes()
    assert after == before.replace(b'name="thickness" value="0.2"', b'name="thickness" value="0.1"')
    again = lint_file(path, run, fix=True)
    assert again is not None and not again.changed and path.read_bytes() == after


def test_fix_only_when_every_user_of_the_material_is_such_a_wall(tmp_path: Path) -> None:
    meshes = {"solid": box([0, -2, 0], [0.2, 2, 3]), "sheet": quad(10.0)}
    path = scene(tmp_path, meshes)
    (f,) = lint(path, unsafe_fixes=True).findings
    assert f.fix is None and not f.hidden_fix  # halving would break the correct sheet
    mats = {"concrete": 0.2, "concrete-sheet": 0.2}
    path = scene(tmp_path, meshes, mats, uses={"sheet": "concrete-sheet"})
    (f,) = lint(path, unsafe_fixes=True).findings
    assert f.fix is not None


def test_fix_writes_a_thickness_where_the_default_applied(tmp_path: Path) -> None:
    path = scene(tmp_path, {"wall": box([0, -2, 0], [0.1, 2, 3])}, {"concrete": None})
    (msg,) = sk411(path)
    assert "thickness 0.10 m" in msg  # Sionna's default thickness
    run = run_settings(CliOverrides(unsafe_fixes=True))
    result = lint_file(path, run, fix=True)
    assert result is not None and result.changed and result.findings == []
    assert (
        '        <float name="thickness" value="0.05"/>\n'
        '        <string name="type" value="concrete"/>\n'
    ) in path.read_text()


def test_cli_unsafe_fixes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = scene(tmp_path, {"wall": box([0, -2, 0], [0.2, 2, 3])})
    monkeypatch.chdir(path.parent)
    runner = CliRunner()
    before = path.read_bytes()
    r = runner.invoke(app, ["lint", "scene.xml", "--fix"], env=ENV)
    assert r.exit_code == 1 and path.read_bytes() == before
    assert "SK411 [wall-crossed-twice]" in r.stdout and "(unsafe fix)" not in r.stdout
    assert "1 hidden fix can be enabled with --unsafe-fixes." in r.stderr
    r = runner.invoke(app, ["lint", "scene.xml", "--unsafe-fixes"], env=ENV)
    assert r.exit_code == 1 and "(unsafe fix)" in r.stdout and path.read_bytes() == before
    r = runner.invoke(app, ["lint", "scene.xml", "--unsafe-fixes", "--format", "json"], env=ENV)
    (finding,) = json.loads(r.stdout)["findings"]
    assert finding["fix"]["applicability"] == "unsafe"
    r = runner.invoke(app, ["lint", "scene.xml", "--fix", "--unsafe-fixes"], env=ENV)
    assert r.exit_code == 0, r.stdout + r.stderr
    assert b'name="thickness" value="0.1"' in path.read_bytes()


def test_config_enables_unsafe_fixes(tmp_path: Path) -> None:
    path = scene(tmp_path, {"wall": box([0, -2, 0], [0.2, 2, 3])})
    (path.parent / "pyproject.toml").write_text("[tool.scenekit.lint]\nunsafe-fixes = true\n")
    runner = CliRunner()
    r = runner.invoke(app, ["lint", str(path)], env=ENV)
    assert "(unsafe fix)" in r.stdout
    r = runner.invoke(app, ["lint", str(path), "--no-unsafe-fixes"], env=ENV)
    assert "(unsafe fix)" not in r.stdout and "hidden fix" in r.stderr


def test_explain() -> None:
    text = explain("SK411")
    assert text == explain("wall-crossed-twice")
    assert "Default severity: **warning**" in text
    assert "centre plane with the full thickness" in text
    assert "half the thickness" in text
    assert "Neither fix removes" in text and "two extra air/material interfaces" in text
    assert "--unsafe-fixes" in text


# -- Sionna's example scenes ---------------------------------------------------------------

EXAMPLE_FINDINGS = {
    "munich": ["mesh-Frauenkirche-itu_marble", "mesh-Neues_Rathaus-itu_marble"],
    "san_francisco": ["mesh-element_1402-wall", "mesh-element_1632-wall"],
}
"""The only thin solids in Sionna's examples: in munich two building parts overlapping by
0.10 m inside one walls mesh, in san_francisco two 0.08 m and 0.12 m fins of a building
outline; each is a sliver of marble (thickness 0.1 m) that a ray crosses twice. Every other
example is clean: a building block's opposite facades are metres apart (two real walls), and
a slit in an outline (faces looking at each other) is two exterior walls, not a slab."""


@pytest.mark.skipif(not HAS_SIONNA, reason="sionna-rt is not installed")
def test_sionna_example_scenes() -> None:
    from scenekit.rt.examples import SIONNA_SCENES, sionna_example_xml

    got = {}
    for name in SIONNA_SCENES:
        result = lint(sionna_example_xml(name), select=["SK4"])
        assert {f.code for f in result.findings} <= {"SK411"}, name
        got[name] = sorted(f.message.split('"')[1] for f in result.findings)
    assert {k: v for k, v in got.items() if v} == EXAMPLE_FINDINGS


# -- the physics, in real Sionna RT --------------------------------------------------------

F_HZ = 3.5e9
D_M = 0.2
C0 = 299_792_458.0
EPS0 = 8.8541878128e-12

WALL = """<scene version="2.1.0">
    <bsdf type="itu-radio-material" id="concrete">
        <string name="type" value="concrete"/>
        <float name="thickness" value="{d}"/>
    </bsdf>
    <shape type="{shape}" id="mesh-wall">
        <transform name="to_world">{transform}</transform>
        <ref id="concrete" name="bsdf"/>
    </shape>
</scene>
"""
BOX = f'<scale x="{D_M / 2}" y="20" z="20"/>'  # faces at x = -0.1 and x = +0.1 m
CENTRE = '<scale x="20" y="20"/><rotate y="1" angle="90"/>'  # one surface at x = 0


def _path_gain_db(rt: ModuleType, path: Path) -> float:
    scene: Any = rt.load_scene(str(path))
    scene.frequency = F_HZ
    scene.tx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
    scene.rx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
    scene.add(rt.Transmitter("tx", position=[-5.0, 0.0, 0.0]))
    scene.add(rt.Receiver("rx", position=[5.0, 0.0, 0.0]))
    paths = rt.PathSolver()(
        scene,
        max_depth=2,
        los=True,
        specular_reflection=False,
        diffuse_reflection=False,
        refraction=True,
        samples_per_src=10**4,
        seed=1,
    )
    valid = np.asarray(paths.valid.numpy())
    assert valid.sum() == 1  # the one straight path through the wall, at normal incidence
    re, im = (np.asarray(x.numpy()) for x in paths.a)
    return float(10 * np.log10((re**2 + im**2).sum()))


@pytest.mark.skipif(not HAS_SIONNA, reason="sionna-rt is not installed")
def test_closed_box_attenuates_one_more_thickness_in_sionna(rt: ModuleType, tmp_path: Path) -> None:
    """Transmitter and receiver 5 m either side of a concrete wall, normal incidence, 3.5 GHz.

    (a) closed box 0.2 m thick with thickness 0.2 (the finding), (b) the same box with
    thickness 0.1 (half on each face), (c) one centre surface with thickness 0.2 (the truth).
    Path lengths are equal (Sionna does not bend refracted rays), so the differences in path
    gain are the slabs alone. Sionna's slab (ITU-R P.2040 eq. 43b) at normal incidence is

        T(d) = (1 - r^2) exp(-j q) / (1 - r^2 exp(-2 j q)),  q = k0 d sqrt(eta),
        r = (1 - sqrt(eta)) / (1 + sqrt(eta)),  eta = eps_r - j sigma / (2 pi f eps0),

    so -20 log10 |T(d)| = 8.686 alpha d + IL + M(d), with the slab attenuation
    alpha = k0 * (-Im sqrt(eta)) [Np/m], k0 = 2 pi f / c, the interface loss of one slab
    (two air/material interfaces) IL = -20 log10 |1 - r^2|, and the multiple-reflection term
    |M(d)| <= -20 log10(1 - |r|^2 exp(-2 alpha d)). Hence

        (a) - (c): excess = -20 log10 |T(d)|       = 8.686 alpha d + IL + M(d)
        (b) - (c): excess = IL + 2 M(d / 2) - M(d)   (the attenuation is the same d)

    The lint flags (a) only.
    """
    from scenekit.materials.itu import load_itu_table

    cases = {
        "a": WALL.format(d=D_M, shape="cube", transform=BOX),
        "b": WALL.format(d=D_M / 2, shape="cube", transform=BOX),
        "c": WALL.format(d=D_M, shape="rectangle", transform=CENTRE),
    }
    gain = {}
    for key, xml in cases.items():
        path = tmp_path / f"{key}.xml"
        path.write_text(xml)
        assert bool(sk411(path)) is (key == "a"), key
        gain[key] = _path_gain_db(rt, path)

    eps_r, sigma = load_itu_table().get("concrete").properties_at(F_HZ)
    eta = complex(eps_r, -sigma / (2 * math.pi * F_HZ * EPS0))
    n = cmath.sqrt(eta)
    k0 = 2 * math.pi * F_HZ / C0
    alpha = -k0 * n.imag  # [Np/m]
    r = (1 - n) / (1 + n)
    slab_db = 20 / math.log(10) * alpha * D_M  # 8.686 alpha d: ~17.5 dB for 0.2 m of concrete
    il_db = -20 * math.log10(abs(1 - r * r))  # ~1.45 dB

    def m_bound(d: float) -> float:
        return -20 * math.log10(1 - abs(r) ** 2 * math.exp(-2 * alpha * d))

    excess_a = gain["c"] - gain["a"]
    excess_b = gain["c"] - gain["b"]
    assert abs(excess_a - (slab_db + il_db)) <= m_bound(D_M) + 0.1, (excess_a, slab_db, il_db)
    assert abs(excess_b - il_db) <= 2 * m_bound(D_M / 2) + m_bound(D_M) + 0.1, (excess_b, il_db)
    assert 0 < excess_b < il_db + 0.5  # the half-thickness fix: within the interface losses


def test_convert_and_simulate_warn_and_reconstruction_never_has_the_trap(tmp_path: Path) -> None:
    """convert prints SK411 for the closed-box wall; the reconstruction's own walls are quads."""
    from typer.testing import CliRunner

    from scenekit.cli.main import app
    from scenekit.lint.crossed import crossed_twice
    from scenekit.scan.reconstruct import reconstruct
    from scenekit.scan.simulate import SimConfig, simulate_bundle

    box = Path(__file__).parent / "fixtures" / "rules" / "SK411_fail.xml"
    res = CliRunner().invoke(app, ["convert", str(box), "-o", str(tmp_path / "conv")])
    assert res.exit_code == 0, res.output
    assert "warning SK411 wall crossed twice" in " ".join(res.output.split())
    assert [f.code for f in crossed_twice(tmp_path / "conv")] == ["SK411"]
    bundle = tmp_path / "bundle"
    simulate_bundle(bundle, SimConfig(rooms=1, seed=3, max_scans=6, furniture=False))
    reconstruct(bundle, tmp_path / "scene")
    assert crossed_twice(tmp_path / "scene") == []
