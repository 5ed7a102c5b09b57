"""Interrupts wait for native code (slsim.interrupts), and the command line
honours SIGTERM whenever it lands: exit 130, nothing written."""

import signal
import subprocess
import sys
import time

import pytest

from slsim import interrupts


def test_an_interrupt_outside_native_code_is_immediate():
    with pytest.raises(KeyboardInterrupt):
        interrupts.request()


def test_an_interrupt_inside_native_code_waits_for_the_outermost_section():
    done = []
    with pytest.raises(KeyboardInterrupt):
        with interrupts.native_section():
            with interrupts.native_section():
                interrupts.request()
                done.append("inner")
            done.append("outer")  # still running: the outer section has not ended
    assert done == ["inner", "outer"]
    with interrupts.native_section():  # the request was used up
        pass


def test_an_error_inside_a_section_keeps_the_request_for_the_next():
    with pytest.raises(ValueError):
        with interrupts.native_section():
            interrupts.request()
            raise ValueError("the renderer failed")
    with pytest.raises(KeyboardInterrupt):
        with interrupts.native_section():
            pass


def test_a_kept_request_stops_the_next_commit(tmp_path):
    """A request kept by a section that failed, with no section after it,
    is raised where outputs would be committed: nothing is."""
    from slsim.products.atomic import committed_directory, committed_files

    for commit in (lambda: committed_directory(tmp_path / "set"), lambda: committed_files(tmp_path / "f.json")):
        with pytest.raises(ValueError):
            with interrupts.native_section():
                interrupts.request()
                raise ValueError("the renderer failed")
        assert interrupts.pending()
        with pytest.raises(KeyboardInterrupt):
            with commit() as staged:
                (staged / "a").write_text("x") if isinstance(staged, type(tmp_path)) else staged[0].write_text("x")
        assert not interrupts.pending()
        assert sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.mark.render
@pytest.mark.slow
@pytest.mark.parametrize("delay_s", [0.3, 1.0, 2.0])
def test_sigterm_during_start_up_exits_130_and_writes_nothing(renderer, scene_dir, tmp_path, delay_s):
    """The signal lands while Mitsuba's extensions load or the scene builds
    (it used to abort the process, or fall back to another variant and
    finish the render)."""
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", "from slsim.cli import main; main()", "render",
                             str(scene_dir / "lunar_polar_day.yaml"), "-o", str(out), "--spp", "4"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay_s)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == []
