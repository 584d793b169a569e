"""The ray-tracing backend: LLVM discovery, variant choice, imports, Open3D and the doctor.

Anything that imports mitsuba/drjit with a possibly bad LLVM runs in a subprocess: a bad
libLLVM aborts the whole process (SIGABRT) at the first kernel compile.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from scenekit.errors import BackendError
from scenekit.rt import backend, doctor
from scenekit.rt.backend import choose_variant, cuda_available, find_libllvm

from .conftest import SKIP_GPU_PRESENT

# Debian's libllvm15 (`make system-deps` installs it): only for the tests in which Dr.Jit really
# loads an LLVM older than 17. Refusing one by its version needs no real library (_old_llvm).
LLVM15 = next(
    iter(sorted(Path("/usr/lib").glob("*-linux-gnu/libLLVM-15.so"))),
    Path("/usr/lib/x86_64-linux-gnu/libLLVM-15.so"),
)
VENV_LIB = Path(sys.prefix) / "lib"
NO_CUDA = not cuda_available()[0]
# Its reason is the one skip tests/conftest.py allows: hardware, which no install step changes.
needs_no_cuda = pytest.mark.skipif(not NO_CUDA, reason=SKIP_GPU_PRESENT)
needs_llvm15 = pytest.mark.skipif(
    not LLVM15.is_file(),
    reason=f"{LLVM15} not installed (make system-deps: apt-get install libllvm15)",
)


@pytest.fixture(autouse=True)
def _clean_env(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DRJIT_LIBLLVM_PATH", raising=False)
    monkeypatch.delenv("SCENEKIT_VARIANT", raising=False)


def _clean_child_env(**extra: str) -> dict[str, str]:
    env = {
        k: v for k, v in os.environ.items() if k not in ("DRJIT_LIBLLVM_PATH", "SCENEKIT_VARIANT")
    }
    env.update(extra)
    return env


def _run_py(
    code: str, env: dict[str, str], timeout: float = 120
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
        check=False,
    )


def _fake_lib(path: Path) -> Path:
    path.write_bytes(b"\x7fELF" + b"\0" * 60)
    return path


def _old_llvm(folder: Path, name: str = "libLLVM-15.so") -> Path:
    """An ELF file laid out like Debian's libllvm15: ``name`` -> ``libLLVM-15.so.1``.

    scenekit reads the version from the file name, so this is refused exactly as the real
    library is, without loading it.
    """
    real = _fake_lib(folder / "libLLVM-15.so.1")
    if name == real.name:
        return real
    link = folder / name
    link.symlink_to(real.name)
    return link


# --- find_libllvm ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "version"),
    [
        ("libLLVM.so.23.1", "23.1"),
        ("libLLVM-19.so", "19"),
        ("libLLVM-19.1.7.so", "19.1.7"),
        ("libLLVM-15.so.1", "15"),
        ("libLLVM-14.0.6.so.1", "14.0.6"),
        ("libLLVM.so", None),
        ("libLLVMgold.so", None),
        ("libLTO.so.23.1", None),
    ],
)
def test_version_from_file_name(name: str, version: str | None) -> None:
    assert backend._version_from_name(Path("/x") / name) == version


def test_version_from_llvm_folder() -> None:
    assert backend._version_from_name(Path("/usr/lib/llvm-19/lib/libLLVM.so")) == "19"


def test_search_picks_newest_usable(tmp_path: Path) -> None:
    _fake_lib(tmp_path / "libLLVM-16.so")
    _fake_lib(tmp_path / "libLLVM-18.1.8.so")
    real = _fake_lib(tmp_path / "libLLVM.so.19.1")
    (tmp_path / "libLLVM.so").symlink_to(real.name)
    (tmp_path / "libLLVM-20.so").write_text("not a library")
    hits = backend._search([tmp_path])
    assert [(p.name, v) for p, v in hits] == [
        ("libLLVM.so.19.1", "19.1"),
        ("libLLVM-18.1.8.so", "18.1.8"),
    ]


def test_find_libllvm_finds_the_wheel() -> None:
    import importlib.metadata
    import re

    path, version = find_libllvm()
    assert path.parent == VENV_LIB.resolve()
    assert path.is_file()
    # The range pyproject declares, not one release: the wheel found is the one installed.
    declared = (Path(__file__).parents[1] / "pyproject.toml").read_text(encoding="utf-8")
    floor = re.search(r'"karellen-llvm-core>=(\d+)', declared)
    assert floor is not None and int(floor.group(1)) == backend.MIN_LLVM_MAJOR
    assert int(version.split(".")[0]) >= backend.MIN_LLVM_MAJOR
    wheel = importlib.metadata.version("karellen-llvm-core")
    assert version.split(".")[0] == wheel.split(".")[0], (version, wheel)


@pytest.mark.parametrize("name", ["libLLVM-15.so", "libLLVM-15.so.1"])
def test_user_llvm15_is_rejected(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, name: str
) -> None:
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", str(_old_llvm(tmp_path, name)))
    with pytest.raises(BackendError, match=r"is LLVM 15, but .*>= 17") as info:
        find_libllvm()
    assert "karellen-llvm-core" in info.value.one_line()
    with pytest.raises(BackendError, match="17"):
        choose_variant()


def test_user_missing_path_is_rejected(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", str(tmp_path / "libLLVM.so.19.1"))
    with pytest.raises(BackendError, match="does not exist"):
        find_libllvm()


def test_user_path_checks(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", str(tmp_path))
    with pytest.raises(BackendError, match="not a shared library"):
        find_libllvm()
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", str(_fake_lib(tmp_path / "libLLVM.so")))
    with pytest.raises(BackendError, match="version"):
        find_libllvm()
    good = _fake_lib(tmp_path / "libLLVM-19.so")
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", str(good))
    assert find_libllvm() == (good, "19")


# --- variant choice -------------------------------------------------------------------------


@needs_no_cuda
def test_choose_variant_defaults_to_llvm_here() -> None:
    info = choose_variant()
    assert info.variant == "llvm_ad_mono_polarized"
    assert info.device == "llvm"
    assert info.llvm_version is not None and int(info.llvm_version.split(".")[0]) >= 17
    assert "CUDA" in info.reason


@pytest.mark.parametrize("value", ["llvm", "LLVM", " llvm_ad_mono_polarized "])
def test_scenekit_variant_llvm(monkeypatch: pytest.MonkeyPatch, value: str) -> None:
    monkeypatch.setenv("SCENEKIT_VARIANT", value)
    info = choose_variant()
    assert info.variant == "llvm_ad_mono_polarized"
    assert "SCENEKIT_VARIANT" in info.reason


@pytest.mark.parametrize("value", ["scalar_rgb", "llvm_ad_rgb", "cuda_ad_rgb", "metal", "gpu"])
def test_scenekit_variant_rejected(monkeypatch: pytest.MonkeyPatch, value: str) -> None:
    monkeypatch.setenv("SCENEKIT_VARIANT", value)
    with pytest.raises(BackendError, match="mono_polarized"):
        choose_variant()


@needs_no_cuda
def test_scenekit_variant_cuda_without_gpu(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SCENEKIT_VARIANT", "cuda")
    with pytest.raises(BackendError, match="CUDA") as info:
        choose_variant()
    assert "SCENEKIT_VARIANT=llvm" in info.value.one_line()


def test_versions_without_heavy_imports() -> None:
    before = {"mitsuba", "drjit", "sionna"} & set(sys.modules)
    got = backend.versions()
    assert set(got) == {"sionna-rt", "mitsuba", "drjit"}
    assert got["sionna-rt"].startswith("2.2")
    assert ({"mitsuba", "drjit", "sionna"} & set(sys.modules)) == before


# --- real imports, in subprocesses ------------------------------------------------------------


def test_import_sionna_rt_sets_llvm_before_mitsuba() -> None:
    code = """
        import json, os, sys
        from scenekit.rt.backend import configure, import_sionna_rt
        assert "mitsuba" not in sys.modules and "drjit" not in sys.modules
        rt = import_sionna_rt()
        import drjit as dr, mitsuba as mi, numpy as np
        scene = rt.load_scene(rt.scene.floor_wall, merge_shapes=False)
        scene.tx_array = rt.PlanarArray(num_rows=1, num_cols=1, pattern="iso", polarization="V")
        scene.rx_array = scene.tx_array
        scene.add(rt.Transmitter("tx", position=[-1.5, -0.5, 1.5]))
        scene.add(rt.Receiver("rx", position=[-1.0, 0.8, 1.8]))
        paths = rt.PathSolver()(scene, max_depth=1, samples_per_src=10**4)
        print(json.dumps({
            "env": os.environ.get("DRJIT_LIBLLVM_PATH"),
            "variant": mi.variant(),
            "llvm": list(dr.detail.llvm_version()),
            "info": configure().llvm_path,
            "paths": int(np.asarray(paths.valid).sum()),
        }))
    """
    proc = _run_py(code, _clean_child_env())
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["env"] == out["info"]
    assert Path(out["env"]).parent == VENV_LIB.resolve()
    assert out["variant"] == "llvm_ad_mono_polarized"
    assert out["llvm"][0] >= 17
    assert out["paths"] >= 1


@needs_llvm15
def test_configure_refuses_an_old_llvm_already_loaded() -> None:
    code = f"""
        import os
        os.environ["DRJIT_LIBLLVM_PATH"] = "{LLVM15}"
        import drjit  # loads LLVM 15 now
        del os.environ["DRJIT_LIBLLVM_PATH"]
        from scenekit.errors import BackendError
        from scenekit.rt.backend import configure
        try:
            configure()
        except BackendError as err:
            print("REFUSED", err.one_line())
        else:
            print("ACCEPTED")
    """
    proc = _run_py(code, _clean_child_env())
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "REFUSED" in proc.stdout
    assert "LLVM 15" in proc.stdout and ">= 17" in proc.stdout


def test_import_open3d_builds_a_point_cloud() -> None:
    import numpy as np

    from scenekit.o3d import import_open3d, libusb_source, open3d_version

    o3d = import_open3d()
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.random.rand(100, 3)))
    assert len(cloud.points) == 100
    assert open3d_version() == o3d.__version__.split("+")[0]
    assert libusb_source() is not None


# --- doctor ---------------------------------------------------------------------------------


def _doctor_app() -> typer.Typer:
    from scenekit.cli import doctor as doctor_cli

    app = typer.Typer()

    @app.callback()
    def _root() -> None:
        """Test app."""

    doctor_cli.register(app)
    return app


def test_doctor_json() -> None:
    result = CliRunner().invoke(_doctor_app(), ["doctor", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["ok"] is True
    assert data["backend"]["variant"].endswith("_ad_mono_polarized")
    assert {"sionna-rt", "mitsuba", "drjit", "open3d", "numpy", "python"} <= set(data["versions"])
    assert data["open3d"]["ok"] is True
    assert data["raytrace"]["ok"] is True
    assert data["raytrace"]["num_paths"] > 0
    assert data["raytrace"]["path_gain_db"] < 0
    assert int(data["raytrace"]["llvm_version"].split(".")[0]) >= 17


def test_doctor_usage_error() -> None:
    result = CliRunner().invoke(_doctor_app(), ["doctor", "--bogus"])
    assert result.exit_code == 2


def test_doctor_with_a_bad_llvm_says_why(tmp_path: Path) -> None:
    code = """
        import typer
        from scenekit.cli import doctor
        app = typer.Typer()
        @app.callback()
        def _root() -> None:
            pass
        doctor.register(app)
        app(["doctor", "--json"])
    """
    proc = _run_py(code, _clean_child_env(DRJIT_LIBLLVM_PATH=str(_old_llvm(tmp_path))))
    assert proc.returncode == 1, proc.stderr[-2000:]
    data = json.loads(proc.stdout)
    assert data["ok"] is False
    assert data["backend"] is None
    assert "LLVM 15" in data["backend_error"] and ">= 17" in data["backend_error"]
    assert data["raytrace"]["ok"] is False
    assert data["problems"]
    assert "error: DRJIT_LIBLLVM_PATH=" in proc.stderr
    assert "Traceback" not in proc.stderr


@needs_llvm15
def test_doctor_survives_a_real_llvm_abort(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """The child really aborts (LLVM 15 at the first kernel compile); the doctor reports it."""
    code = (
        "import drjit as dr; from drjit.llvm import Float; "
        "print(dr.maximum(Float([1, 2, 5]), Float([3, 3, 3])))"
    )
    monkeypatch.setattr(doctor, "_smoke_argv", lambda: [sys.executable, "-c", code])
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", str(LLVM15))
    monkeypatch.setenv("HOME", str(tmp_path))  # a fresh kernel cache, so it must compile
    result = doctor._run_smoke(timeout_s=60)
    assert not result.ok
    assert result.returncode is not None and result.returncode < 0
    assert result.error is not None and "SIGABRT" in result.error
    assert "DRJIT_LIBLLVM_PATH" in result.error
    assert "LLVM ERROR" in result.stderr_tail


def test_doctor_smoke_timeout(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(
        doctor, "_smoke_argv", lambda: [sys.executable, "-c", "import time; time.sleep(30)"]
    )
    result = doctor._run_smoke(timeout_s=1)
    assert not result.ok
    assert result.error is not None and "did not finish" in result.error
