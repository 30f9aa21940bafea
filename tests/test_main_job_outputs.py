"""The main job's outputs: every output option is checked before the episode, and outputs are written atomically,
so a bad option or a failure never replaces an earlier picture (issue 14)."""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from policies.atomic import atomic_path

pytest.importorskip("PIL", reason="the main job's pictures need Pillow (the render extra)")

ROOT = Path(__file__).resolve().parents[1]
EARLIER = b"an earlier result"


def main_job(tmp_path: Path, *args: str, prelude: str = "") -> subprocess.CompletedProcess:
    """`python -m policies.run` on a 5 s episode in tmp_path; `prelude` runs first (e.g. to hide a module)."""
    code = f"{prelude}import sys; from policies.run import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, "--robots", "3", "--distance", "0.6", "--time-limit", "5",
                           "--quiet", *args], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


@pytest.fixture
def earlier(tmp_path):
    """out/episode.gif and out/final.png from an earlier run, which a refused run must leave as they are."""
    (tmp_path / "out").mkdir()
    for name in ("episode.gif", "final.png"):
        (tmp_path / "out" / name).write_bytes(EARLIER)
    return tmp_path


def assert_refused_before_the_episode(result: subprocess.CompletedProcess, folder: Path, *words: str) -> None:
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
    assert all(w in result.stderr for w in words) and len(result.stderr.strip().splitlines()) == 2, result.stderr
    assert "trial:" not in result.stdout, "the episode started"
    assert sorted(p.name for p in (folder / "out").iterdir()) == ["episode.gif", "final.png"]
    assert all((folder / "out" / n).read_bytes() == EARLIER for n in ("episode.gif", "final.png"))


@pytest.mark.parametrize("args, words", [
    (["--gif-size", "0"], ["argument --gif-size", "0"]),
    (["--gif-size", "100000"], ["argument --gif-size"]),
    (["--gif", "out/x.avi"], ["argument --gif", ".gif or .mp4"]),
    (["--png", "out/x.jpg"], ["argument --png", ".png"]),
    (["--png", "out"], ["argument --png"]),
    (["--gif", "out/final.png/x.gif"], ["argument --gif", "not writable"]),
])
def test_a_bad_output_option_is_refused_before_the_episode(earlier, args, words):
    assert_refused_before_the_episode(main_job(earlier, *args), earlier, *words)


@pytest.mark.parametrize("module, output, words", [
    ("PIL", [], ["argument --png", "Pillow", "chainenv[render]"]),
    ("imageio", ["--png", "", "--gif", "out/episode.mp4"], ["argument --gif", "imageio", "chainenv[render]"]),
])
def test_a_missing_writer_is_named_before_the_episode(earlier, module, output, words):
    hide = f"sys.modules[{module!r}] = None; "  # what Python does for a module that is not installed
    result = main_job(earlier, *output, prelude=f"import sys; {hide}")
    assert_refused_before_the_episode(result, earlier, *words)


def test_a_run_replaces_its_outputs_whole_and_leaves_no_temporary_files(earlier):
    result = main_job(earlier, "--gif-every", "1")
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in (earlier / "out").iterdir()) == ["episode.gif", "final.png"]
    assert (earlier / "out" / "final.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (earlier / "out" / "episode.gif").read_bytes()[:6] == b"GIF89a"
    assert oct((earlier / "out" / "final.png").stat().st_mode & 0o777) == oct(0o666 & ~_umask())


def test_a_write_that_fails_leaves_the_earlier_file_and_no_temporary(tmp_path):
    target = tmp_path / "final.png"
    target.write_bytes(EARLIER)
    with pytest.raises(RuntimeError), atomic_path(target) as temporary:
        assert temporary.parent == tmp_path and temporary.suffix == ".png" and temporary != target
        temporary.write_bytes(b"half a pict")
        raise RuntimeError("the disk filled up")
    assert target.read_bytes() == EARLIER
    assert list(tmp_path.iterdir()) == [target]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_write_that_fails_at_the_end_of_the_run_leaves_the_earlier_outputs(earlier):
    """The OS refuses files over 8 kB (RLIMIT_FSIZE): the final PNG fits, the episode GIF does not."""
    def small_files_only() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG instead
        resource.setrlimit(resource.RLIMIT_FSIZE, (8000, 8000))

    code = "import sys; from policies.run import main; sys.exit(main(sys.argv[1:]))"
    result = subprocess.run([sys.executable, "-c", code, "--robots", "3", "--distance", "0.6", "--time-limit", "60",
                             "--quiet", "--gif-every", "1"], cwd=earlier, capture_output=True, text=True,
                            timeout=120, env={**os.environ, "PYTHONPATH": str(ROOT)}, preexec_fn=small_files_only)
    assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr
    assert "cannot write" in result.stderr and "episode.gif" in result.stderr, result.stderr
    assert (earlier / "out" / "episode.gif").read_bytes() == EARLIER
    assert (earlier / "out" / "final.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # the one that fitted
    assert sorted(p.name for p in (earlier / "out").iterdir()) == ["episode.gif", "final.png"]
