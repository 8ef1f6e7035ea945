import pytest

from torch_mppi import view


def test_resolve_a_file_a_run_folder_and_a_sweep(tmp_path):
    run = tmp_path / "outputs" / "run"
    run.mkdir(parents=True)
    (run / "recording.rrd").write_bytes(b"")
    assert view.resolve(run / "recording.rrd") == [run / "recording.rrd"]
    assert view.resolve(run) == [run / "recording.rrd"]
    sweep = tmp_path / "multirun"
    for job in ("1", "0"):
        (sweep / job).mkdir(parents=True)
        (sweep / job / "recording.rrd").write_bytes(b"")
    assert view.resolve(sweep) == [sweep / "0" / "recording.rrd", sweep / "1" / "recording.rrd"]
    other = tmp_path / "other"
    other.mkdir()
    (other / "mine.rrd").write_bytes(b"")
    assert view.resolve(other) == [other / "mine.rrd"]


def test_resolve_errors(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        view.resolve(tmp_path / "nope")
    with pytest.raises(ValueError, match="recording.enabled=false"):
        view.resolve(tmp_path)
    (tmp_path / "metrics.json").write_text("{}")
    with pytest.raises(ValueError, match="not an .rrd"):
        view.resolve(tmp_path / "metrics.json")


def test_viewer_command_binds_to_loopback(tmp_path, capsys):
    (tmp_path / "recording.rrd").write_bytes(b"")
    cmd = view.viewer_command([tmp_path / "recording.rrd"], web=True, new=True)
    assert cmd[0].endswith("rerun") and cmd[1] == str(tmp_path / "recording.rrd")
    assert cmd[cmd.index("--bind") + 1] == "127.0.0.1" and "--web-viewer" in cmd and "--new" in cmd
    assert view.main([str(tmp_path), "--dry-run"]) == 0  # prints, never starts the viewer
    out = capsys.readouterr().out
    assert "recording.rrd --bind 127.0.0.1" in out
    with pytest.raises(SystemExit):
        view.main([str(tmp_path / "missing"), "--dry-run"])


def test_display_check_follows_the_environment():
    assert not view.has_display({}, "linux")
    assert view.has_display({"DISPLAY": ":0"}, "linux") and view.has_display({"WAYLAND_DISPLAY": "wayland-0"}, "linux")
    assert view.has_display({}, "darwin") and view.has_display({}, "win32")


def test_without_a_display_it_says_to_use_web_and_which_ports(tmp_path, monkeypatch, capsys):
    (tmp_path / "recording.rrd").write_bytes(b"")
    monkeypatch.setattr(view, "has_display", lambda: False)
    monkeypatch.setattr(view.os, "execv", lambda *a: pytest.fail("the viewer must not start"))
    assert view.main([str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--web" in err and "9090" in err and "9876" in err and "ssh -L" in err


def test_the_viewer_replaces_this_process(tmp_path, monkeypatch):
    """exec, not a child: a signal to ``python -m torch_mppi.view`` reaches the viewer, nothing is orphaned."""
    (tmp_path / "recording.rrd").write_bytes(b"")

    class Exec(Exception):  # os.execv never returns: stand in for it
        pass

    def execv(path, args):
        raise Exec(path, args)

    monkeypatch.setattr(view.os, "execv", execv)
    monkeypatch.setattr(view.os, "name", "posix")
    monkeypatch.setattr(view.subprocess, "call", lambda *a, **k: pytest.fail("no child process"))
    with pytest.raises(Exec) as replaced:
        view.main([str(tmp_path), "--web"])
    path, args = replaced.value.args
    assert path == args[0] and args[0].endswith("rerun") and "--web-viewer" in args
