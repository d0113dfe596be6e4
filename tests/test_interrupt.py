"""cavis.interrupt: a stop signal is never lost, even where Python swallows its exception.

Each case runs a short script in a fresh interpreter (signal handlers are
process-wide) and checks what it printed and left on disk.
"""

import signal
import subprocess
import sys
import textwrap

import pytest

from cavis import interrupt
from faults import default_stop_signals


def script(tmp_path, body, timeout=60):
    code = textwrap.dedent("""
        import os, signal, sys, time
        from pathlib import Path
        from cavis import interrupt
        from cavis.atomic import atomic_path
        interrupt.handle_stop_signals()
        here = Path(sys.argv[1])
    """) + textwrap.dedent(body)
    return subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True,
                          timeout=timeout, preexec_fn=default_stop_signals)


def test_a_signal_swallowed_by_a_finalizer_still_stops_the_rename(tmp_path):
    (tmp_path / "out.txt").write_text("old")
    run = script(tmp_path, """
        class Finalized:
            def __del__(self):  # as h5py's and weakref's callbacks: an exception here is "ignored"
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.2)

        with atomic_path(here / "out.txt") as tmp:
            tmp.write_text("new")
            Finalized()  # the signal's exception dies in __del__; the block goes on
            print("went on")
    """)
    assert run.stdout.strip() == "went on"  # Python did swallow it ...
    assert run.returncode == 1 and "Interrupted: SIGINT" in run.stderr  # ... but the rename raised it again
    assert "Exception ignored" not in run.stderr
    assert (tmp_path / "out.txt").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]  # no temporary file left


def test_a_signal_during_commit_is_delivered_after_the_outputs_are_whole(tmp_path):
    run = script(tmp_path, """
        try:
            with interrupt.commit():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.1)
                (here / "a").write_text("a")
                (here / "b").write_text("b")
        except interrupt.Interrupted as exc:
            print("raised after the block", exc.signum)
    """)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["raised", "after", "the", "block", str(int(signal.SIGTERM))]
    assert (tmp_path / "a").read_text() == "a" and (tmp_path / "b").read_text() == "b"


def test_an_ignored_signal_stays_ignored(tmp_path):
    code = textwrap.dedent("""
        import os, signal, time
        signal.signal(signal.SIGHUP, signal.SIG_IGN)  # as nohup does
        from cavis import interrupt
        interrupt.handle_stop_signals()
        os.kill(os.getpid(), signal.SIGHUP)
        time.sleep(0.1)
        interrupt.check()
        print("still here", signal.getsignal(signal.SIGINT) is not signal.default_int_handler)
    """)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                         preexec_fn=default_stop_signals)
    assert run.returncode == 0 and run.stdout.split() == ["still", "here", "True"], run.stderr


@pytest.mark.parametrize("signum", interrupt.STOP_SIGNALS)
def test_the_exit_code_is_the_shells(signum):
    assert interrupt.exit_code(signum) == 128 + int(signum)
    assert interrupt.Interrupted(signum).signum == int(signum)
    assert isinstance(interrupt.Interrupted(signum), KeyboardInterrupt)  # code that handles Ctrl-C handles all


def test_handlers_are_not_installed_outside_the_main_thread():
    import threading

    before = {s: signal.getsignal(s) for s in interrupt.STOP_SIGNALS}
    t = threading.Thread(target=interrupt.handle_stop_signals)
    t.start()
    t.join()
    assert {s: signal.getsignal(s) for s in interrupt.STOP_SIGNALS} == before


@pytest.mark.gl
@pytest.mark.parametrize("where", ["a render of the VTK renderer", "a view's screenshot", "a .vti writer"])
def test_a_signal_inside_a_vtk_observer_stops_the_command_instead_of_vtk_ending_the_process(tmp_path, where):
    # VTK ends the process (exit 1, "Caught a Ctrl-C within python") when a KeyboardInterrupt leaves one
    # of its Python observers; the signal is sent from inside one, so it lands there unless deferred
    from cavis.gl import available_backends

    if not available_backends():
        pytest.skip("no OpenGL library")
    body = {
        "a render of the VTK renderer": """
            import cavis
            from cavis.render import make_renderer
            from cavis.render._vtk.framebuffer import OffscreenTarget
            target = OffscreenTarget(64, 48)
            target.window.AddObserver("StartEvent", lambda *_: os.kill(os.getpid(), signal.SIGINT))
            run = lambda: target.render()
        """,
        "a view's screenshot": """
            import pyvista as pv
            from cavis.analysis._plotter import screenshot
            p = pv.Plotter(off_screen=True, window_size=(64, 48))
            p.add_mesh(pv.Sphere())
            p.render()
            p.ren_win.AddObserver("StartEvent", lambda *_: os.kill(os.getpid(), signal.SIGINT))
            run = lambda: screenshot(p)
        """,
        "a .vti writer": """
            import pyvista as pv
            from cavis.analysis import files
            from vtkmodules.vtkIOXML import vtkXMLImageDataWriter
            real = vtkXMLImageDataWriter
            def noisy():
                w = real()
                w.AddObserver("StartEvent", lambda *_: os.kill(os.getpid(), signal.SIGINT))
                return w
            import vtkmodules.vtkIOXML
            vtkmodules.vtkIOXML.vtkXMLImageDataWriter = noisy
            image = pv.ImageData(dimensions=(3, 3, 3))
            image.point_data["a"] = range(27)
            run = lambda: files.write_vti(image, here / "a.vti")
        """,
    }[where]
    body = textwrap.dedent(body) + textwrap.dedent("""
        try:
            run()
        except KeyboardInterrupt as exc:
            print("stopped", exc.signum)
    """)
    out = script(tmp_path, body)
    assert out.returncode == 0 and out.stdout.split() == ["stopped", str(int(signal.SIGINT))], out.stdout + out.stderr
    assert "Caught a Ctrl-C" not in out.stderr and not list(tmp_path.iterdir())


def test_a_deferred_block_holds_a_signal_from_its_code_and_its_threads_and_raises_it_after(tmp_path):
    # blocked, not only recorded: no system call of VTK's or Mesa's sees it, and a thread started inside
    # (llvmpipe's) never takes it; it is raised when the block ends, at a place of Python's own
    out = script(tmp_path, """
        import threading
        seen = {}
        def thread_mask():
            seen["thread"] = signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, [])
        try:
            with interrupt.deferred():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.2)
                seen["inside"] = interrupt.received()
                seen["pending"] = signal.SIGTERM in signal.sigpending()
                t = threading.Thread(target=thread_mask)
                t.start()
                t.join()
            print("not stopped")
        except KeyboardInterrupt as exc:
            print("stopped", exc.signum, seen["inside"], seen["pending"], seen["thread"])
        print("main blocks", signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, []))
    """)
    assert out.stdout.split() == ["stopped", str(int(signal.SIGTERM)), "None", "True", "True", "main", "blocks",
                                  "False"], out.stdout + out.stderr



@pytest.mark.parametrize("taken_by", ["main thread", "other thread"])
def test_a_deferred_block_inside_another_or_inside_delivered_to_leaves_the_signal_to_the_outer_block(
        tmp_path, taken_by):
    # the inner block may run in a C++ callback of the outer one's (a VTK module imported in an observer), or
    # in an event loop that stops itself (delivered_to): a signal that arrives when the inner one ends (the
    # main thread's, blocked till then), or that another thread took while the blocks were open (numpy's
    # BLAS threads take process signals: recorded then, it once got lost in delivered_to), is the outer one's
    out = script(tmp_path, """
        import threading
        done = threading.Event()
        taker = threading.Thread(target=done.wait)  # started before the blocks: the signal is not blocked in it
        taker.start()
        target = taker.ident if %r == "other thread" else threading.main_thread().ident
        try:
            with interrupt.deferred():
                with interrupt.deferred():
                    signal.pthread_kill(target, signal.SIGTERM)
                    time.sleep(0.2)
                print("inner ended", interrupt.received())
            print("not stopped")
        except KeyboardInterrupt as exc:
            print("stopped", exc.signum)
        interrupt.reset()
        handed = []
        with interrupt.delivered_to(handed.append):
            with interrupt.deferred():
                signal.pthread_kill(target, signal.SIGHUP)
                time.sleep(0.2)
            time.sleep(0.1)
            print("handed", *handed)
        done.set()
        taker.join()
    """ % taken_by)
    assert out.stdout.split() == ["inner", "ended", str(int(signal.SIGTERM)) if taken_by == "other thread" else
                                  "None", "stopped", str(int(signal.SIGTERM)), "handed", str(int(signal.SIGHUP))], (
        out.stdout + out.stderr)


@pytest.mark.parametrize("vtk_first", [False, True], ids=["handlers first", "vtkmodules first"])
def test_a_signal_while_a_vtk_module_initializes_stops_the_import_instead_of_a_segfault(tmp_path, vtk_first):
    # a VTK extension module's initialization calls vtkmodules.on_vtk_module_init and dereferences its
    # result unchecked (vtkPythonUtil::AddModule): an exception raised in there was a SIGSEGV (issue 31's
    # view crashes, a stop signal during the imports); the signal is sent from inside that call
    pytest.importorskip("vtkmodules")
    out = script(tmp_path, """
        import vtkmodules
        if %r:
            interrupt.handle_stop_signals()  # VTK's finder came first: cavis's steps in front of it
        real = vtkmodules.on_vtk_module_init
        def noisy(name):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.2)  # the signal's exception would be raised here, inside VTK's C++
            return real(name)
        vtkmodules.on_vtk_module_init = noisy
        try:
            from vtkmodules.vtkCommonMath import vtkMatrix4x4
            print("not stopped")
        except KeyboardInterrupt as exc:
            print("stopped", exc.signum)
        interrupt.reset()  # (a received signal stops every later deferred block too)
        vtkmodules.on_vtk_module_init = real
        from vtkmodules.vtkCommonMath import vtkMatrix4x4  # imported again, whole
        print(vtkMatrix4x4().GetElement(0, 0))
    """ % vtk_first)
    assert out.returncode == 0 and out.stdout.split() == ["stopped", str(int(signal.SIGINT)), "1.0"], (
        f"exit {out.returncode}\n{out.stdout}{out.stderr}")

def test_python_m_cavis_knows_it_is_the_command(tmp_path):
    # after its outcome the command ignores stop signals (cavis.cli._settled), which it can do only when
    # it knows it is the command: python -m cavis is, once running, the module cavis.__main__
    code = textwrap.dedent("""
        import runpy, signal, sys
        import cavis.cli
        seen = []
        real = cavis.cli._settled
        def spy():
            real()
            seen.append((cavis.interrupt.is_command(), signal.getsignal(signal.SIGTERM) == signal.SIG_IGN))
        cavis.cli._settled = spy
        sys.argv = [sys.argv[0], "check", sys.argv[1]]
        try:
            runpy.run_module("cavis", run_name="__main__", alter_sys=True)
        except SystemExit:
            pass
        print(seen)
    """)
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "none.nc")], capture_output=True, text=True,
                         timeout=60, preexec_fn=default_stop_signals)
    assert out.stdout.strip() == "[(True, True)]", out.stdout + out.stderr
    plain = subprocess.run([sys.executable, "-c", "import cavis.interrupt as i; print(i.is_command())"],
                           capture_output=True, text=True, timeout=60)
    assert plain.stdout.strip() == "False"  # a script that imports cavis is not the command


#: runs ``python -m cavis --version`` in-process with a KeyboardInterrupt raised on entering one function of
#: cavis (argv[1]: its file under cavis/, argv[2]: its name), as a Ctrl-C that lands there would
INTERRUPTED_AT = """
import os, runpy, sys
file, name = sys.argv[1], sys.argv[2]

def tracer(frame, event, arg):
    code = frame.f_code
    if event == "call" and code.co_name == name and code.co_filename.replace(os.sep, "/").endswith("/cavis/" + file):
        raise KeyboardInterrupt
    return None

sys.orig_argv, sys.argv = [sys.executable, "-m", "cavis", "--version"], ["-m", "--version"]
sys.settrace(tracer)
runpy.run_module("cavis", run_name="__main__", alter_sys=True)
"""


@pytest.mark.parametrize("file, name, before", [
    ("interrupt.py", "<module>", True),  # cavis.interrupt's imports
    ("interrupt.py", "is_command", True),
    ("interrupt.py", "hold_at_start", True),  # stop-signal trials at 0.07 s land here (stop 35's CI)
    ("interrupt.py", "Interrupted", True),  # a class body run by that import (a trial at 0.06 s)
    ("_accessor_hook.py", "<module>", False),  # after hold_at_start: a Ctrl-C there is cavis's to report
    ("cli/__init__.py", "main", False),
])
def test_the_trials_call_only_a_traceback_of_the_start_up_before_cavis(file, name, before):
    from stop_signals import Stopped, before_cavis

    run = subprocess.run([sys.executable, "-c", INTERRUPTED_AT, file, name], capture_output=True, text=True,
                         timeout=60, preexec_fn=default_stop_signals)
    assert run.returncode == -signal.SIGINT and f"in {name}" in run.stderr, run.stderr
    assert before_cavis(Stopped(run.returncode, run.stdout, run.stderr, False, False), signal.SIGINT) is before


def test_a_signal_inside_an_extension_modules_initialization_is_raised_after_it(tmp_path):
    # _decimal's initialization runs Python code (collections.namedtuple): a Ctrl-C there used to raise in the
    # middle of it, as in pybind11's inits (Matplotlib's), which then fail with "ImportError: initialization
    # failed" that a library probing Matplotlib swallows, and Python aborted at exit (a stop-signal trial)
    run = script(tmp_path, """
        import traceback
        assert "_decimal" not in sys.modules
        SKIP = ("importlib", f"{os.sep}cavis{os.sep}", "contextlib")

        def hook(frame, event, arg):  # the first Python function that _decimal's initialization calls
            if event != "call" or any(s in frame.f_code.co_filename for s in SKIP):
                return
            f = frame.f_back
            while f is not None:
                if (f.f_code.co_name == "create_module" and "_bootstrap_external" in f.f_code.co_filename
                        and getattr(f.f_locals.get("spec"), "name", None) == "_decimal"):
                    sys.setprofile(None)
                    os.kill(os.getpid(), signal.SIGINT)
                    return
                f = f.f_back

        sys.setprofile(hook)
        try:
            import _decimal
        except KeyboardInterrupt as exc:
            *_, where, last = traceback.extract_tb(exc.__traceback__)  # last: the handler; where: what it stopped
            print(last.name, os.path.basename(where.filename), where.name)
        sys.setprofile(None)
        interrupt.reset()
        import _decimal
        print(_decimal.Decimal(1) + 1)
    """)
    assert run.returncode == 0 and run.stderr == "", run.stderr  # no second initialization's warning
    raised, work = run.stdout.split("\n")[:2]
    assert raised in ("_handler signal.py pthread_sigmask", "_handler interrupt.py _blocked"), raised  # after it
    assert work == "2"
