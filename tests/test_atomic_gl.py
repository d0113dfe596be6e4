"""Atomic writes leave nothing behind on failure; the GL check names the fix."""

import os

import pytest

import cavis.gl as gl
from cavis.atomic import atomic_path
from cavis.errors import CavisError, GLUnavailableError


@pytest.fixture(autouse=True)
def _keep_the_gl_choice():
    """require_gl writes its choice into the environment: put back what this process had."""
    before = os.environ.get("VTK_DEFAULT_OPENGL_WINDOW")
    yield
    if before is None:
        os.environ.pop("VTK_DEFAULT_OPENGL_WINDOW", None)
    else:
        os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = before


def test_atomic_path_renames_on_success(tmp_path):
    target = tmp_path / "sub" / "out.txt"
    with atomic_path(target) as tmp:
        tmp.write_text("hello")
        assert not target.exists()
    assert target.read_text() == "hello"
    assert list(target.parent.iterdir()) == [target]


def test_atomic_path_gives_the_usual_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        with atomic_path(tmp_path / "out.txt") as tmp:
            tmp.write_text("x")
    finally:
        os.umask(old)
    assert (tmp_path / "out.txt").stat().st_mode & 0o777 == 0o644


def test_atomic_path_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "out.txt"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_atomic_path_keeps_the_old_file_on_failure(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("new")
            raise RuntimeError("boom")
    assert target.read_text() == "old"


def test_require_gl_without_any_library_says_what_to_install(monkeypatch):
    monkeypatch.delenv("VTK_DEFAULT_OPENGL_WINDOW", raising=False)
    monkeypatch.setattr(gl, "_loadable", lambda name: False)
    with pytest.raises(GLUnavailableError) as err:
        gl.require_gl()
    assert "libosmesa6" in str(err.value)
    assert isinstance(err.value, CavisError)


def test_require_gl_prefers_egl_then_osmesa(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("VTK_DEFAULT_OPENGL_WINDOW", raising=False)
    monkeypatch.setattr(gl, "_loadable", lambda name: name == "OSMesa")
    assert gl.require_gl() == "vtkOSOpenGLRenderWindow"
    assert os.environ["VTK_DEFAULT_OPENGL_WINDOW"] == "vtkOSOpenGLRenderWindow"
    monkeypatch.delenv("VTK_DEFAULT_OPENGL_WINDOW")
    monkeypatch.setattr(gl, "_loadable", lambda name: name in ("EGL", "GL", "OSMesa"))
    assert gl.require_gl() == "vtkEGLRenderWindow"


def test_require_gl_unsets_an_empty_override(monkeypatch):
    monkeypatch.setenv("VTK_DEFAULT_OPENGL_WINDOW", "")
    monkeypatch.setattr(gl, "_loadable", lambda name: name == "OSMesa")
    monkeypatch.delenv("DISPLAY", raising=False)
    assert gl.require_gl() == "vtkOSOpenGLRenderWindow"


def test_import_cavis_needs_no_vtk():
    import subprocess
    import sys

    code = "import sys, cavis, cavis.scene, cavis.cli; sys.exit('vtk' in sys.modules or 'pyvista' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_buffers_beyond_the_gl_limits_are_refused_before_a_window_is_made(monkeypatch):
    """The limits are read from the context: a GL smaller than the scene's bound refuses in one line."""
    import cavis.gl
    from cavis.errors import CavisError
    from cavis.scene import default_scene

    if not cavis.gl.available_backends():
        pytest.skip("no OpenGL library")
    limits = cavis.gl.gl_limits()
    assert min(limits.values()) >= 1024  # read from a real context
    monkeypatch.setattr(cavis.gl, "gl_limits", lambda: {**limits, "GL_MAX_RENDERBUFFER_SIZE": 256})
    from cavis.render.vtk_billboard import VTKBillboardRenderer

    with pytest.raises(CavisError, match=r"image of 400x300 pixels: .* at most 256 pixels a side \(GL_MAX_RENDERBUFFER_SIZE\)"):
        VTKBillboardRenderer(default_scene())
    sun = default_scene().replace(**{"camera.width": 100, "camera.height": 80, "render.sun_pass": "paper",
                                     "render.sun_resolution": 512})
    with pytest.raises(CavisError, match="render.sun_resolution"):
        VTKBillboardRenderer(sun)
