"""``cavis bench frame --scattering``: the frames it times are drawn with the scattering asked for."""

import pytest

from cavis.cli import main


@pytest.mark.parametrize("scattering", ["single", "multiple"])
def test_the_frame_benchmark_times_the_scattering_asked_for(scattering, capsys, monkeypatch):
    import cavis.bench.frame as frame

    seen = []
    real = frame.time_frames

    def spy(scene, *args, **kwargs):
        seen.append(scene.optics.scattering)
        return real(scene, *args, **kwargs)

    monkeypatch.setattr(frame, "time_frames", spy)
    assert main(["bench", "frame", "--frames", "1", "--configs", "paper", "--animation", "0",
                 "--scattering", scattering]) == 0
    out = capsys.readouterr().out
    assert seen == [scattering]
    assert f"{scattering} scattering" in out and "frame" in out


def test_an_unknown_scattering_is_bad_input(capsys):
    assert main(["bench", "frame", "--scattering", "triple"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("cavis: error: ") and "invalid choice" in err


def test_the_realistic_configuration_times_the_realistic_scene(capsys, monkeypatch):
    import cavis.bench.frame as frame
    from cavis.scene import default_scene

    seen = []
    real = frame.time_frames

    def spy(scene, *args, **kwargs):
        seen.append(scene)
        return real(scene, *args, **kwargs)

    monkeypatch.setattr(frame, "time_frames", spy)
    assert main(["bench", "frame", "--frames", "1", "--configs", "realistic", "--animation", "1"]) == 0
    out = capsys.readouterr().out
    assert seen == [default_scene("realistic")]  # its own scattering, sky, exposure and curve
    assert "the realistic scene" in out and "animation (cavis render's loop, vtk)" in out
