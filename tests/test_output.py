"""Output folders: `-o DIR` never deletes what pdcodegen did not write, and a replacement is
atomic (the old or the new result at every instant, also under kill -9 and concurrent runs)."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from spec_mutator import run_cli

from pdcodegen.errors import PdcodegenError
from pdcodegen.output import MANIFEST, check_replaceable, recover, write_result

ROOT = Path(__file__).resolve().parents[1]
ONELINK = ROOT / "derive" / "onelink.yaml"


def _run(*args, cwd=None) -> subprocess.CompletedProcess:
    """`pdcodegen ARGS` by the console script's main in this process (in `cwd`), answered as a
    finished process; kill -9, concurrent runs and resource limits below use real processes."""
    argv = [str(a) for a in args]
    with contextlib.chdir(cwd or os.getcwd()):
        status, err, _ = run_cli(argv)
    return subprocess.CompletedProcess(["pdcodegen", *argv], status, "", err)


def _one_clean_line(done: subprocess.CompletedProcess) -> None:
    assert len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert "Traceback" not in done.stderr


def _precious(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    thesis = folder / "thesis.txt"
    thesis.write_text("precious")
    return thesis


def _short_onelink(tmp_path: Path) -> Path:
    spec = tmp_path / "onelink.yaml"
    spec.write_text(ONELINK.read_text().replace("t_final: 20", "t_final: 0.05"))
    return spec


@pytest.mark.parametrize("command", ["derive", "prove", "simulate"])
def test_the_issue_reproduction_keeps_thesis_txt(tmp_path, command):
    thesis = _precious(tmp_path / "d")
    args = [command, _short_onelink(tmp_path), "-o", tmp_path / "d", "--quiet"]
    if command == "simulate":
        args[2:2] = ["--controller", "linear", "--path", "python"]
    done = _run(*args)
    assert done.returncode == 0, done.stderr
    assert thesis.read_text() == "precious"
    result = {"derive": "onelink", "prove": "onelink/proof", "simulate": "onelink/linear"}[command]
    assert (tmp_path / "d" / result / MANIFEST).is_file()


def test_report_refuses_a_folder_it_did_not_write(tmp_path):
    thesis = _precious(tmp_path / "d")
    done = _run("report", _short_onelink(tmp_path), "-o", tmp_path / "d")
    assert done.returncode == 2
    _one_clean_line(done)
    assert "thesis.txt" in done.stderr
    assert sorted(p.name for p in (tmp_path / "d").iterdir()) == ["thesis.txt"]
    assert thesis.read_text() == "precious"


def test_a_result_folder_with_a_foreign_file_is_refused_and_untouched(tmp_path):
    spec = _short_onelink(tmp_path)
    assert _run("derive", spec, "-o", tmp_path, "--quiet").returncode == 0
    extra = tmp_path / "onelink" / "notes.txt"
    extra.write_text("mine")
    done = _run("derive", spec, "-o", tmp_path)
    assert done.returncode == 2
    _one_clean_line(done)
    assert "notes.txt" in done.stderr and "did not write" in done.stderr
    assert extra.read_text() == "mine"


def test_an_edited_generated_file_is_not_overwritten(tmp_path):
    target = tmp_path / "robot"
    write_result(target, {"robot.c": "generated"})
    (target / "robot.c").write_text("hand edit")
    with pytest.raises(PdcodegenError, match="changed since pdcodegen wrote it"):
        write_result(target, {"robot.c": "regenerated"})
    assert (target / "robot.c").read_text() == "hand edit"


def test_dot_as_output_folder(tmp_path):
    spec = _short_onelink(tmp_path)
    work = tmp_path / "work"
    thesis = _precious(work)
    done = _run("derive", spec, "-o", ".", "--quiet", cwd=work)
    assert done.returncode == 0, done.stderr
    assert (work / "onelink" / "onelink.c").is_file()
    done = _run("report", spec, "-o", ".", cwd=work)  # `.` itself would be the result folder
    assert done.returncode == 2
    _one_clean_line(done)
    assert thesis.read_text() == "precious"


def test_a_symlink_in_place_of_the_result_is_refused_and_left_alone(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    _precious(elsewhere)
    out = tmp_path / "out"
    out.mkdir()
    (out / "onelink").symlink_to(elsewhere)
    done = _run("derive", _short_onelink(tmp_path), "-o", out)
    assert done.returncode == 2
    _one_clean_line(done)
    assert "symbolic link" in done.stderr
    assert sorted(p.name for p in out.iterdir()) == ["onelink"]  # no hidden debris
    assert (out / "onelink").is_symlink()
    assert sorted(p.name for p in elsewhere.iterdir()) == ["thesis.txt"]


@pytest.mark.parametrize("where", ["file", "beneath-file"])
def test_output_naming_a_file_is_bad_input(tmp_path, where):
    afile = tmp_path / "afile"
    afile.write_text("x")
    out = afile if where == "file" else afile / "sub"
    done = _run("prove", _short_onelink(tmp_path), "-o", out, "--quiet")
    assert done.returncode == 2
    _one_clean_line(done)
    assert afile.read_text() == "x"


def test_read_only_output_is_an_environment_error(tmp_path):
    if os.geteuid() == 0:
        # root ignores permissions: use a read-only bind of tmpfs-like semantics instead
        ro = Path("/proc/self")  # a folder nobody may create entries in, even root
        done = _run("prove", _short_onelink(tmp_path), "-o", ro, "--quiet")
    else:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        done = _run("prove", _short_onelink(tmp_path), "-o", ro, "--quiet")
    assert done.returncode == 2
    _one_clean_line(done)
    assert "cannot write" in done.stderr or "not a folder" in done.stderr


# --- atomic replacement ------------------------------------------------------------------------

_KILLER = textwrap.dedent(
    """
    import os, sys, shutil
    from pathlib import Path
    import pdcodegen.output as out

    step, after, no_exchange = int(sys.argv[1]), sys.argv[2] == "after", sys.argv[3] == "1"
    count = [0]

    def killing(real):
        def call(*a, **k):
            count[0] += 1
            if count[0] == step and not after:
                os._exit(137)
            result = real(*a, **k)
            if count[0] == step and after:
                os._exit(137)
            return result
        return call

    if no_exchange:
        out._renameat2 = lambda *a: False
    out._renameat2 = killing(out._renameat2)
    out.os.rename = killing(os.rename)
    out.os.fsync = killing(os.fsync)
    out.os.chmod = killing(os.chmod)
    out.shutil.rmtree = killing(shutil.rmtree)
    out.tempfile.mkdtemp = killing(out.tempfile.mkdtemp)
    files = {f"f{i}.txt": "new %d" % i for i in range(3)}
    out.write_result(Path(sys.argv[4]), files)
    print(count[0])
    """
)


def _contents(folder: Path) -> dict[str, str]:
    return {
        p.relative_to(folder).as_posix(): p.read_text()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != MANIFEST
    }


@pytest.mark.parametrize("no_exchange", [False, True], ids=["renameat2", "fallback"])
def test_kill_at_every_step_leaves_the_old_or_the_new_result(tmp_path, no_exchange):
    old = {f"f{i}.txt": f"old {i}" for i in range(2)}
    new = {f"f{i}.txt": f"new {i}" for i in range(3)}
    script = tmp_path / "killer.py"
    script.write_text(_KILLER)
    step, finished = 1, False
    while not finished:
        for when in ("before", "after"):
            root = tmp_path / f"s{step}{when}"
            target = root / "robot"
            write_result(target, old)
            done = subprocess.run(
                [sys.executable, str(script), str(step), when, str(int(no_exchange)), str(target)],
                capture_output=True,
                text=True,
                timeout=60,
            )
            assert done.returncode in (0, 137), done.stderr
            finished |= done.returncode == 0
            if no_exchange:
                # without renameat2 there is a window between two renames; the next run (or
                # `recover`) puts the old result back before anything else
                recover(target)
            # renameat2: at every instant the old or the new result, complete and verified by
            # its manifest
            check_replaceable(target)
            assert _contents(target) in (old, new), (step, when)
            # the next run repairs what the killed one left and leaves no debris
            write_result(target, new)
            assert _contents(target) == new
            assert sorted(p.name for p in root.iterdir()) == ["robot"]
        step += 1
        assert step < 40


def test_eight_concurrent_derives_into_one_folder(tmp_path):
    spec = _short_onelink(tmp_path)
    out = tmp_path / "out"
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "pdcodegen", "derive", str(spec), "-o", str(out), "--quiet"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(8)
    ]
    results = [(p.wait(timeout=600), p.stderr.read()) for p in procs]
    assert all(code == 0 for code, _ in results), results
    assert sorted(p.name for p in out.iterdir()) == ["onelink"]
    check_replaceable(out / "onelink")
    manifest = json.loads((out / "onelink" / MANIFEST).read_text())
    assert sorted(manifest["files"]) == sorted(
        p.name for p in (out / "onelink").iterdir() if p.name != MANIFEST
    )


# --- folders the user made, and a full disk (issue 23) -----------------------------------------


def _result_with_a_user_folder(target: Path) -> Path:
    """A result folder pdcodegen wrote (one listed file in a sub-folder) plus an empty folder
    the user made in it."""
    write_result(target, {"a.txt": "mine to replace", "figures/b.txt": "also"})
    check_replaceable(target)  # a folder holding listed files is pdcodegen's
    made = target / "figures" / "drafts"
    made.mkdir()
    return made


@pytest.mark.parametrize("command", ["derive", "simulate", "identify", "report"])
def test_an_empty_folder_the_user_made_in_a_result_is_refused(tmp_path, command):
    spec = _short_onelink(tmp_path)
    out = tmp_path / "out"
    args = {
        "derive": (["derive", spec], out / "onelink"),
        "simulate": (["simulate", spec, "--controller", "linear", "--path", "python"],
                     out / "onelink" / "linear"),
        "identify": (["identify", spec, tmp_path / "absent.csv"], out / "onelink" / "identify"),
        "report": (["report", spec], out),
    }  # fmt: skip
    argv, target = args[command]
    made = _result_with_a_user_folder(target)
    done = _run(*argv, "-o", out, "--quiet")
    assert done.returncode == 2, done.stderr
    _one_clean_line(done)
    assert "holds the folder figures/drafts, which pdcodegen did not write" in done.stderr
    assert made.is_dir() and (target / "a.txt").read_text() == "mine to replace"


def test_a_failed_write_removes_only_the_folders_it_created(tmp_path, monkeypatch):
    import errno

    from pdcodegen import output

    def full(folder, files):  # the disk fills up while the files are written
        (folder / "half.txt").write_text("x")
        raise OSError(errno.ENOSPC, "No space left on device", str(folder / "half.txt"))

    existing = tmp_path / "existing"
    existing.mkdir()
    monkeypatch.setattr(output, "_write_tree", full)
    with pytest.raises(PdcodegenError) as caught:
        write_result(existing / "new" / "deeper" / "robot", {"f.txt": "x"})
    message = str(caught.value)
    assert message.startswith(f"{existing / 'new' / 'deeper' / 'robot' / 'half.txt'}: ")
    assert "No space left on device" in message and ".pdcodegen" not in message
    assert existing.is_dir() and list(existing.iterdir()) == []
    # a folder that existed before, even empty, stays; so does a result already in place
    (existing / "kept").mkdir()
    with pytest.raises(PdcodegenError):
        write_result(existing / "kept" / "robot", {"f.txt": "x"})
    assert (existing / "kept").is_dir()
    monkeypatch.undo()
    write_result(existing / "kept" / "robot", {"f.txt": "old"})
    monkeypatch.setattr(output, "_write_tree", full)
    with pytest.raises(PdcodegenError):
        write_result(existing / "kept" / "robot", {"f.txt": "new"})
    assert _contents(existing / "kept" / "robot") == {"f.txt": "old"}
    assert sorted(p.name for p in (existing / "kept").iterdir()) == ["robot"]


def test_a_file_size_limit_leaves_no_new_folders(tmp_path):
    # the real thing: RLIMIT_FSIZE makes a write fail with EFBIG, as a full disk would
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

    spec = _short_onelink(tmp_path)
    parent = tmp_path / "existing"
    parent.mkdir()
    done = subprocess.run(
        [sys.executable, "-m", "pdcodegen", "derive", str(spec), "-o", str(parent / "a" / "b"),
         "--quiet"],
        capture_output=True, text=True, timeout=300, preexec_fn=limit,
    )  # fmt: skip
    assert done.returncode == 2, done.stderr
    _one_clean_line(done)
    assert f"{parent / 'a' / 'b' / 'onelink'}/" in done.stderr and ".pdcodegen" not in done.stderr
    assert "File too large" in done.stderr
    assert list(parent.iterdir()) == []


def test_names_longer_than_the_file_system_takes_are_refused_before_work(tmp_path):
    long = "r" * 256
    done = _run("prove", _short_onelink(tmp_path), "-o", tmp_path / long, "--quiet")
    assert done.returncode == 2
    _one_clean_line(done)
    assert "the output name has 256 bytes; the file system takes at most 255" in done.stderr
    assert len(done.stderr) < 300
    # a name that fits, whose staging name would not if it were built from the whole name
    target = tmp_path / ("s" * 250)
    write_result(target, {"f.txt": "x"})
    write_result(target, {"f.txt": "y"})
    assert _contents(target) == {"f.txt": "y"}
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["onelink.yaml", target.name])
