"""Worker processes sharing a step: the same states as one process, and clear failures."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

from cavis.automaton import CloudAutomaton, team
from cavis.automaton.rules import StepKernel
from cavis.errors import CavisError
from cavis.scene import ControlPoint, Keyframe, Lattice, Scene, Seeding

from .states import random_state


def _scene(shape, t_ext, background, seed=7):
    control = (
        ControlPoint((Keyframe(step=0, position=(3, 3, 1), p_hum=0.6, p_act=0.1, p_ext=0.0, radius=4.0),
                      Keyframe(step=6, position=(20, 9, 4), p_hum=0.2, p_act=0.3, p_ext=0.05, radius=6.0))),
    )
    return Scene(lattice=Lattice(shape=shape, t_ext=t_ext, boundary="periodic-xy"),
                 seeding=Seeding(seed=seed, background=background, control=control))


def _seeded_scene(shape, t_ext=2, seed=8):
    return Scene(lattice=Lattice(shape=shape, t_ext=t_ext), seeding=Seeding(seed=seed, background=(0.02, 0.01, 0.002)))


def _assert_same(got, want, label=""):
    """Two states (dicts of arrays) are equal."""
    for name, value in want.items():
        np.testing.assert_array_equal(got[name], value, err_msg=f"{label}{name}")


def _step_together(ca, ref, steps):
    """Step both automata, checking after every step that their states agree."""
    for _ in range(steps):
        ca.step()
        ref.step()
        _assert_same(ca.state(), ref.state())


def _same_as_one_process(ca, scene, steps):
    _step_together(ca, CloudAutomaton(scene=scene, workers=1), steps)


@pytest.mark.parametrize("t_ext", [0, 4])
@pytest.mark.parametrize("background", [(0.0, 0.0, 0.0), (0.02, 0.002, 0.0), (0.01, 0.01, 0.01)])
def test_seeded_runs_equal_one_process(t_ext, background):
    """Each process seeds its own slices from positions drawn by the parent: same states, same RNG use."""
    shape = (70, 13, 11)
    scene = _scene(shape, t_ext, background)
    rng = np.random.default_rng(1)
    start = random_state(rng, shape, t_ext, reachable=True)
    runs = []
    for workers, block_words in ((1, 16384), (2, 200), (3, 500)):
        ca = CloudAutomaton(scene=scene, workers=workers, block_words=block_words)
        assert ca.workers == workers
        ca.set_state(**start)
        states = []
        for _ in range(10):
            ca.step()
            states.append(ca.state())
        runs.append((states, ca._rng.bit_generator.state))
    for states, rng_state in runs[1:]:
        assert rng_state == runs[0][1]
        for a, b in zip(states, runs[0][0]):
            _assert_same(a, b)
    assert runs[0][0][-1]["cld"].any() and runs[0][0][-1]["hum"].any()  # something happened


def test_positions_map_grows():
    """A step that seeds more than the shared positions map holds gets a bigger one."""
    shape = (64, 64, 4)
    scene = Scene(lattice=Lattice(shape=shape), seeding=Seeding(seed=3, background=(0.5, 0.5, 0.5)))
    one = CloudAutomaton(scene=scene, workers=1)
    two = CloudAutomaton(scene=scene, workers=2)
    _step_together(two, one, 3)
    assert len(two._stepper._positions) > 4096  # 3 x 16384 x 0.5 / 2 positions a step go to the worker


def test_default_workers_follow_size_and_environment(monkeypatch):
    monkeypatch.delenv(team.ENV_WORKERS, raising=False)
    small = StepKernel((80, 80, 10), 5, False)
    assert small.nz * small.slice < team.MIN_PARALLEL_WORDS
    assert team.default_workers(small) == 1
    big = StepKernel((256, 256, 64), 5, False)
    assert team.default_workers(big) == len(os.sched_getaffinity(0))
    monkeypatch.setenv(team.ENV_WORKERS, "1")
    assert team.default_workers(big) == 1
    assert CloudAutomaton((256, 256, 8)).workers == 1
    monkeypatch.setenv(team.ENV_WORKERS, "two")
    with pytest.raises(CavisError, match="CAVIS_CA_WORKERS must be an integer"):
        team.default_workers(big)


def test_split_z_covers_every_slice_once():
    for nz in (1, 2, 7, 64):
        for parts in (1, 2, 3, 100):
            ranges = team.split_z(nz, parts)
            assert len(ranges) == min(parts, nz)
            assert [z for a, b in ranges for z in range(a, b)] == list(range(nz))


def test_a_dead_worker_is_a_clear_error_and_the_team_recovers():
    shape = (64, 16, 8)
    ca = CloudAutomaton(shape, workers=2)
    ca.step()
    worker = ca._stepper._team[0]
    os.kill(worker.proc.pid, signal.SIGKILL)
    worker.proc.wait()
    with pytest.raises(CavisError, match=r"automaton worker process \d+ exited unexpectedly \(exit code -9\)"):
        ca.step()
    again = CloudAutomaton(shape, workers=2)  # a new automaton gets a live worker
    assert again.workers == 2
    again.step(2)


def test_no_shared_memory_falls_back_to_one_process(monkeypatch):
    def refuse(items):
        raise OSError("no room")

    monkeypatch.setattr(team, "_shared_memory", refuse)
    ca = CloudAutomaton((64, 16, 8), workers=2)
    assert ca.workers == 1
    ca.step(2)


def test_shared_memory_has_no_name_to_leave_behind():
    """The maps are anonymous (memfd, or a file unlinked at once) and reach the workers as descriptors."""
    folders = [f for f in ("/dev/shm", "/tmp") if os.path.isdir(f)]
    before = {f: {n for n in os.listdir(f) if n.startswith("cavis-ca-")} for f in folders}
    scene = Scene(lattice=Lattice(shape=(64, 64, 4)), seeding=Seeding(seed=3, background=(0.1, 0.1, 0.1)))
    ca = CloudAutomaton(scene=scene, workers=2)
    ca.step(3)
    assert ca.workers == 2
    for f in folders:
        assert {n for n in os.listdir(f) if n.startswith("cavis-ca-")} == before[f]
    fd = team._shared_memory(10)
    try:
        assert os.fstat(fd).st_size == 80
    finally:
        os.close(fd)


def test_workers_exit_when_their_parent_is_killed(tmp_path):
    import subprocess
    import sys
    import time

    code = (
        "import sys\n"
        "from cavis.automaton import CloudAutomaton\n"
        "ca = CloudAutomaton((64, 16, 8), workers=2)\n"
        "ca.step()\n"
        "print(ca._stepper._team[0].proc.pid, flush=True)\n"
        "sys.stdin.read()\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    pid = int(parent.stdout.readline())
    parent.kill()
    parent.wait()
    for _ in range(100):
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        try:  # a zombie of ours? (it is not: its parent was the killed process)
            if open(f"/proc/{pid}/stat").read().split()[2] == "Z":
                return
        except OSError:
            return
        time.sleep(0.05)
    os.kill(pid, signal.SIGKILL)
    pytest.fail(f"worker {pid} outlived its parent")


def test_dask_workers_share_the_cores_with_the_automaton(monkeypatch):
    """Each local Dask worker gets its share of the cores for the step processes too."""
    from cavis.distributed import worker_env

    monkeypatch.setattr(os, "cpu_count", lambda: 4)
    env = worker_env(2)
    assert env[team.ENV_WORKERS] == env["LP_NUM_THREADS"] == "2"
    monkeypatch.setenv(team.ENV_WORKERS, env[team.ENV_WORKERS])
    assert team.default_workers(StepKernel((256, 256, 64), 5, False)) == 2


def test_no_room_for_the_positions_map_seeds_in_the_parent(monkeypatch):
    """A full /dev/shm when the positions map must grow: the parent sets the workers' bits after them."""
    shape = (64, 64, 4)
    scene = Scene(lattice=Lattice(shape=shape), seeding=Seeding(seed=3, background=(0.5, 0.5, 0.5)))
    one = CloudAutomaton(scene=scene, workers=1)
    two = CloudAutomaton(scene=scene, workers=2)
    assert two.workers == 2

    def full(items):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(team, "_shared_memory", full)
    _step_together(two, one, 3)
    assert two._stepper._positions is None  # never handed over


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_a_forked_child_steps_its_own_copy(tmp_path):
    """After fork the child must neither write the parent's shared states nor use its workers."""
    shape = (64, 32, 8)
    scene = Scene(lattice=Lattice(shape=shape, t_ext=2), seeding=Seeding(seed=5, background=(0.01, 0.01, 0.001)))
    ca = CloudAutomaton(scene=scene, workers=2)
    ref = CloudAutomaton(scene=scene, workers=1)
    ca.step(3)
    ref.step(3)
    out = tmp_path / "child.npz"
    pid = os.fork()
    if pid == 0:  # the child: same steps on its own copy (the RNG state is inherited too)
        code = 1
        try:
            ca.step(4)
            np.savez(out, **ca.state())
            code = 0 if ca._stepper.workers == 1 else 3
        finally:
            os._exit(code)
    ca.step(4)  # the parent, at the same time
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
    ref.step(4)
    child = np.load(out)
    _assert_same(ca.state(), ref.state(), "parent ")
    _assert_same(child, ref.state(), "child ")
    ca.step()  # the parent's workers still serve it
    assert ca._stepper.workers == 2


def test_ctrl_c_is_left_to_the_parent():
    """SIGINT (Ctrl-C reaches the whole process group) does not kill a worker."""
    import time

    ca = CloudAutomaton((64, 16, 8), workers=2)
    ca.step()
    worker = ca._stepper._team[0]
    os.kill(worker.proc.pid, signal.SIGINT)
    time.sleep(0.2)
    assert worker.alive()
    ca.step(2)


def test_a_failed_attach_leaves_the_team_in_step(monkeypatch):
    """One of three workers fails to attach: the automaton runs alone, later ones are right."""
    shape = (64, 16, 9)
    scene = _seeded_scene(shape)
    real = team._Team.take

    def take_one_dead(self, n):
        workers, key = real(self, n)
        workers[-1].kill()
        return workers, key

    monkeypatch.setattr(team._Team, "take", take_one_dead)
    assert CloudAutomaton(scene=scene, workers=3).workers == 1
    monkeypatch.undo()
    ca = CloudAutomaton(scene=scene, workers=3)
    assert ca.workers == 3
    _same_as_one_process(ca, scene, 12)


def test_losing_any_worker_breaks_only_that_step_and_the_team_recovers():
    shape = (64, 16, 9)
    scene = _seeded_scene(shape)
    ca = CloudAutomaton(scene=scene, workers=3)
    ca.step()
    victim = ca._stepper._team[1]  # not the first one
    os.kill(victim.proc.pid, signal.SIGKILL)
    victim.proc.wait()
    with pytest.raises(CavisError, match="exited unexpectedly"):
        ca.step()
    with pytest.raises(CavisError, match="did not finish"):
        ca.step()  # half a step was taken: refused until set_state
    with pytest.raises(CavisError, match="did not finish"):
        ca.state()
    z = np.zeros(shape, bool)
    ca.set_state(hum=~z, act=z, cld=z, ext=z)
    assert ca.workers == 1  # it goes on alone
    ca.step(2)
    again = CloudAutomaton(scene=scene, workers=3)  # new workers, in step with the parent
    assert again.workers == 3
    _same_as_one_process(again, scene, 12)


def test_an_interrupted_step_is_refused_until_set_state(monkeypatch):
    shape = (64, 16, 9)
    scene = _seeded_scene(shape)
    ca = CloudAutomaton(scene=scene, workers=2)
    ca.step(2)

    def interrupted():
        raise KeyboardInterrupt

    monkeypatch.setattr(ca, "_draw", interrupted)
    with pytest.raises(KeyboardInterrupt):
        ca.step()
    monkeypatch.undo()
    with pytest.raises(CavisError, match="set_state"):
        ca.step()
    assert ca.workers == 2  # the workers answered the interrupted step: still in step
    start = CloudAutomaton(scene=scene, workers=1).state()
    ca.set_state(**start)
    ref = CloudAutomaton(scene=scene, workers=1)
    ref.set_state(**start)
    ca._rng = np.random.default_rng(1)
    ref._rng = np.random.default_rng(1)
    ca._drawn, ref._drawn = [], []
    _step_together(ca, ref, 6)


def test_an_automaton_collected_during_a_step_does_not_disturb_it(monkeypatch):
    """Finalisers may run inside a step (the GC): their messages wait for the next exchange."""
    shape = (64, 16, 9)
    scene = _seeded_scene(shape)
    other = CloudAutomaton(scene=scene, workers=3)
    ca = CloudAutomaton(scene=scene, workers=3)
    real = ca._draw

    def draw_and_collect():
        other._stepper._finalizer()  # what the GC would do to an unreachable automaton
        return real()

    monkeypatch.setattr(ca, "_draw", draw_and_collect)
    ca.step()
    monkeypatch.undo()
    assert not team._team.gone  # queued during the step, sent when it ended
    ref = CloudAutomaton(scene=scene, workers=1)
    ref.step()
    _assert_same(ca.state(), ref.state())
    _step_together(ca, ref, 8)


def test_a_positions_map_that_cannot_be_mapped_seeds_in_the_parent(monkeypatch):
    shape = (64, 64, 4)
    scene = Scene(lattice=Lattice(shape=shape), seeding=Seeding(seed=3, background=(0.5, 0.5, 0.5)))
    two = CloudAutomaton(scene=scene, workers=2)
    one = CloudAutomaton(scene=scene, workers=1)
    real = team.map_fd

    def no_positions(fd, shape, dtype=np.uint64):
        if dtype == np.int64:
            raise OSError(12, "Cannot allocate memory")
        return real(fd, shape, dtype)

    monkeypatch.setattr(team, "map_fd", no_positions)
    _step_together(two, one, 3)
    assert two.workers == 2 and two._stepper._positions is None


def test_long_lifetimes_do_not_recompile_the_kernel_every_step():
    ca = CloudAutomaton((64, 16, 9), t_ext=33, workers=1)
    ca.step(3)
    programs = dict(ca._stepper.kernel._programs)
    ca.step(70)
    assert ca._stepper.kernel._programs.keys() == programs.keys()


def test_an_automaton_whose_shared_workers_another_lost_goes_on_alone():
    shape = (64, 16, 9)
    scene = _seeded_scene(shape)
    a = CloudAutomaton(scene=scene, workers=3)
    b = CloudAutomaton(scene=scene, workers=3)
    ref = CloudAutomaton(scene=scene, workers=1)
    for ca in (a, b, ref):
        ca.step()
    assert set(a._stepper._team) == set(b._stepper._team)  # one team serves both
    os.kill(a._stepper._team[1].proc.pid, signal.SIGKILL)
    with pytest.raises(CavisError, match="exited unexpectedly"):
        a.step()
    _step_together(b, ref, 5)  # b's step had not started: no error, no loss
    assert b.workers == 1


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_a_fork_inside_a_step_leaves_the_parent_whole(tmp_path, monkeypatch):
    shape = (64, 16, 9)
    scene = _seeded_scene(shape)
    ca = CloudAutomaton(scene=scene, workers=3)
    ref = CloudAutomaton(scene=scene, workers=1)
    ca.step()
    ref.step()
    real, child = ca._draw, []

    def draw_and_fork():
        strata = real()
        pid = os.fork()
        if pid == 0:
            child.append(True)
        else:
            child.append(pid)
        return strata

    monkeypatch.setattr(ca, "_draw", draw_and_fork)
    try:
        ca.step()
    except CavisError as exc:
        if child == [True]:  # the child: its copy is refused, it must not touch the parent's workers
            os._exit(0 if "forked during an automaton step" in str(exc) else 5)
        raise
    finally:
        if child == [True]:
            os._exit(6)
    monkeypatch.undo()
    _, status = os.waitpid(child[0], 0)
    assert os.waitstatus_to_exitcode(status) == 0
    ref.step()
    _step_together(ca, ref, 3)
    assert ca.workers == 3


def test_states_not_copied_into_a_fork_are_refused():
    ca = CloudAutomaton((64, 16, 9), workers=2)
    ca.step()
    stepper = ca._stepper
    stepper._snapshot = None
    stepper._unshare()  # what the child does when the parent had no memory for the copy
    with pytest.raises(CavisError, match="could not be copied"):
        ca.step()
    with pytest.raises(CavisError, match="could not be copied"):
        ca.state()


def test_a_failed_worker_step_does_not_leave_its_descriptor_in_the_stream():
    """The positions (and a new map's descriptor) of a step the worker could not do are read and dropped."""
    shape = (64, 16, 9)
    scene = _seeded_scene(shape)
    ca = CloudAutomaton(scene=scene, workers=2)
    ref = CloudAutomaton(scene=scene, workers=1)
    worker = ca._stepper._team[0]
    fd = team._shared_memory(16)
    try:
        with team._team.lock:
            worker.send(("step", -1, 0, None, False, True, 0, 1))  # no automaton has key -1
            worker.send(("seed", -1, 16, []), fd=fd)
            with pytest.raises(CavisError, match="KeyError"):
                worker.reply()
    finally:
        os.close(fd)
    _step_together(ca, ref, 6)
    assert ca.workers == 2


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc")
def test_workers_unmap_an_automaton_once_it_is_gone():
    import gc

    def maps(pid):
        with open(f"/proc/{pid}/maps") as fh:
            return sum("cavis-ca" in line for line in fh)

    keep = CloudAutomaton((64, 16, 9), workers=2)
    keep.step()
    pid = keep._stepper._team[0].proc.pid
    before = maps(pid)
    gone = CloudAutomaton((64, 16, 9), workers=2)
    gone.step()
    assert maps(pid) > before
    del gone
    gc.collect()
    keep.step()  # any exchange; the detach itself went out when the automaton was collected
    assert maps(pid) == before
