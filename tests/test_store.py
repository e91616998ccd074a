"""Stores that know what they hold: nothing is replaced unasked, chunks survive a power cut,
and a chunk that does not verify is computed again."""

import json
import os

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

import pamjoint as pj
from pamjoint.atlas import atlas as A
from pamjoint.atlas.store import AtlasStore, StoreBusy, StoreWarning
from pamjoint.cli import main
from pamjoint.errors import ParameterError

PN = np.linspace(1e5, 3e5, 6)
DP = np.linspace(2e4, 1e5, 5)


def test_grids_with_the_same_coordinate_bytes_are_different_atlases(tmp_path):
    """[1e4, 2e4] x [3e4, 4e4, 5e4] and [1e4] x [2e4, 3e4, 4e4, 5e4] concatenate to the same
    bytes; each coordinate is hashed with its name and length, so the second call does not
    get the first one's dataset back: it is refused, and computed with overwrite."""
    store = tmp_path / "s.nc"
    first = pj.atlas([1e4, 2e4], [3e4, 4e4, 5e4], 0.1, store=store)
    assert first.sizes == {"p_nominal": 2, "delta_p": 3}
    with pytest.raises(ParameterError, match="already holds another atlas"):
        pj.atlas([1e4], [2e4, 3e4, 4e4, 5e4], 0.1, store=store)
    second = pj.atlas([1e4], [2e4, 3e4, 4e4, 5e4], 0.1, store=store, overwrite=True)
    assert second.sizes == {"p_nominal": 1, "delta_p": 4}
    xr.testing.assert_identical(second, pj.atlas([1e4], [2e4, 3e4, 4e4, 5e4], 0.1))


@pytest.mark.parametrize("content", [b"my notes\n", bytes(range(256)) * 4])
def test_a_file_that_is_not_an_atlas_is_refused_before_computing(tmp_path, content):
    store = tmp_path / "notes.nc"
    store.write_bytes(content)
    seen = []
    with pytest.raises(ParameterError, match="a file that is not a pamjoint atlas"):
        pj.atlas(PN, DP, 0.1, store=store, progress=lambda d, t: seen.append(d))
    assert store.read_bytes() == content and not seen
    assert not (tmp_path / "notes.nc.partial").exists()
    pj.atlas(PN, DP, 0.1, store=store, overwrite=True)
    assert store.read_bytes() != content


def test_a_folder_or_a_missing_folder_is_refused_at_once(tmp_path):
    (tmp_path / "d.nc").mkdir()
    with pytest.raises(ParameterError, match="is a folder; pamjoint never replaces a folder"):
        pj.atlas(PN, DP, 0.1, store=tmp_path / "d.nc")
    with pytest.raises(ParameterError, match="does not exist"):
        pj.atlas(PN, DP, 0.1, store=tmp_path / "nowhere" / "a.nc")
    assert not list(tmp_path.glob("*.partial"))


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write in any folder")
def test_an_unwritable_folder_is_refused_at_once(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(ParameterError, match="cannot write"):
            pj.atlas(PN, DP, 0.1, store=ro / "a.nc")
    finally:
        ro.chmod(0o755)


def _interrupted(tmp_path, monkeypatch, stop_at=3):
    monkeypatch.setattr(A, "_POINTS_PER_CHUNK", 5)  # one row per chunk: 6 chunks
    store = tmp_path / "atlas.nc"

    def stop(done, total):
        if done == stop_at:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        pj.atlas(PN, DP, 0.1, store=store, progress=stop, workers=1)
    chunks = sorted((tmp_path / "atlas.nc.partial").glob("chunk_*.npy"))
    assert len(chunks) >= stop_at
    return store, chunks


@pytest.mark.parametrize("damage", ["empty", "flipped", "zeros"])
def test_a_damaged_chunk_is_recomputed_with_a_warning(tmp_path, monkeypatch, damage):
    """A zero-length chunk, flipped bytes, or zeros of the right shape under a valid name:
    each fails its checksum and is computed again; the result is the uninterrupted one."""
    store, chunks = _interrupted(tmp_path, monkeypatch)
    victim = chunks[1]
    if damage == "empty":
        victim.write_bytes(b"")
    elif damage == "flipped":
        data = bytearray(victim.read_bytes())
        data[-40] ^= 0xFF
        victim.write_bytes(bytes(data))
    else:
        arr = np.load(victim)
        np.save(victim, np.zeros_like(arr))
        victim.rename(victim.with_name(victim.name))  # same name, wrong content
    with pytest.warns(StoreWarning, match="does not verify"):
        ds = pj.atlas(PN, DP, 0.1, store=store, workers=1)
    xr.testing.assert_identical(ds, pj.atlas(PN, DP, 0.1))
    assert store.exists() and not (tmp_path / "atlas.nc.partial").exists()


def test_chunks_are_written_whole(tmp_path, monkeypatch):
    """No temporary file is left behind; every chunk verifies; the manifest names the atlas."""
    store, chunks = _interrupted(tmp_path, monkeypatch)
    partial = tmp_path / "atlas.nc.partial"
    assert not [p for p in partial.iterdir() if p.name.startswith(".")]
    manifest = json.loads((partial / "manifest.json").read_text())
    assert "signature" in manifest
    import hashlib

    for c in chunks:
        assert hashlib.sha256(c.read_bytes()).hexdigest()[:16] == c.stem.rsplit("_", 1)[1]


def test_cli_refuses_and_overwrites(tmp_path):
    target = tmp_path / "out.nc"
    target.write_text("keep me")
    args = [
        "atlas",
        "--p-nominal",
        "1e5:3e5:4",
        "--delta-p",
        "2e4:1e5:3",
        "--width",
        "0.1",
        "-o",
        str(target),
        "--quiet",
    ]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 2
    assert res.stderr.count("\n") == 1 and "not a pamjoint atlas" in res.stderr
    assert target.read_text() == "keep me"
    res = CliRunner().invoke(main, [*args, "--overwrite"])
    assert res.exit_code == 0 and "wrote atlas" in res.stdout
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 0 and "read the finished atlas back" in res.stdout


# --- one writer, a checksum: stores no second writer can spoil ----------------------------
_ATLAS_ARGS = ["--p-nominal", "1e5:3e5:50", "--delta-p", "2e4:1e5:50", "--width", "0.1"]


@pytest.mark.slow
def test_two_writers_never_publish_a_wrong_store(tmp_path):
    """Two processes on one store path, ten times: each ends refused (exit 2, naming the
    other writer) or with the one right atlas (written, or read back after the other)."""
    import subprocess
    import sys

    direct = pj.atlas(np.linspace(1e5, 3e5, 50), np.linspace(2e4, 1e5, 50), 0.1)
    cmd = [sys.executable, "-m", "pamjoint", "atlas", *_ATLAS_ARGS, "--quiet", "--workers", "1"]
    for trial in range(10):
        store = tmp_path / f"t{trial}.nc"
        procs = [
            subprocess.Popen([*cmd, "-o", str(store)], stderr=subprocess.PIPE, text=True)
            for _ in range(2)
        ]
        results = [(p.wait(), p.stderr.read()) for p in procs]
        for p in procs:
            p.stderr.close()
        assert sorted(rc for rc, _ in results)[0] == 0, results
        for rc, err in results:
            assert rc in (0, 2), err
            if rc == 2:
                assert "is being written by process" in err and len(err.splitlines()) == 1
        with xr.open_dataset(store, engine="h5netcdf") as ds:
            ds = ds.load()
        xr.testing.assert_identical(ds, direct)
        assert not list(tmp_path.glob(f".t{trial}.nc.*.tmp"))
        assert not (tmp_path / f"t{trial}.nc.lock").exists()


def test_a_second_writer_is_refused_or_waits(tmp_path):
    import json as _json
    import subprocess
    import sys
    import threading
    import time

    store = tmp_path / "busy.nc"
    lock = tmp_path / "busy.nc.lock"
    hold = (  # a live process holds the store's lock as a writer does
        "import fcntl, json, os, socket, sys, time\n"
        f"fd = os.open({str(lock)!r}, os.O_CREAT | os.O_RDWR)\n"
        "fcntl.flock(fd, fcntl.LOCK_EX)\n"
        "os.write(fd, json.dumps({'pid': os.getpid(), 'host': socket.gethostname()}).encode())\n"
        "print('held', flush=True)\n"
        "time.sleep(30)\n"
    )
    sleeper = subprocess.Popen([sys.executable, "-c", hold], stdout=subprocess.PIPE, text=True)
    try:
        assert sleeper.stdout.readline() == "held\n"
        with pytest.raises(StoreBusy, match=f"being written by process {sleeper.pid}"):
            pj.atlas(PN, DP, 0.1, store=store)
        threading.Timer(1.0, sleeper.kill).start()  # it dies: the system lets go of its lock
        t0 = time.monotonic()
        ds = pj.atlas(PN, DP, 0.1, store=store, wait=True)
        assert time.monotonic() - t0 >= 0.9 and ds.sizes == {"p_nominal": 6, "delta_p": 5}
    finally:
        sleeper.kill()
        sleeper.wait()
        sleeper.stdout.close()
    assert not (tmp_path / "busy.nc.lock").exists()
    assert _json  # noqa: B018


def test_a_flipped_bit_in_a_finished_store_is_refused(tmp_path):
    store = tmp_path / "f.nc"
    ds = pj.atlas(PN, DP, 0.1, store=store)
    raw = bytearray(store.read_bytes())
    i = bytes(raw).find(ds["amplitude_deg"].values.tobytes()[8:16])
    assert i > 0
    raw[i + 3] ^= 0x10  # one bit of one amplitude
    store.write_bytes(bytes(raw))
    with pytest.raises(ParameterError, match="a damaged atlas store.*--overwrite"):
        pj.atlas(PN, DP, 0.1, store=store)
    again = pj.atlas(PN, DP, 0.1, store=store, overwrite=True)
    xr.testing.assert_identical(again, ds)


def test_every_atlas_runs_through_the_one_engine(monkeypatch, tmp_path):
    """A joint's atlas and a walker's are each a GridRun that ``engine.run`` stores,
    resumes and reports (a model's is a joint's: tests/test_third_plant.py); the two
    grids' signatures differ, so neither reads the other's store."""
    from pamjoint.atlas import engine
    from pamjoint.model.walkers import SimplestWalker

    runs, real = [], engine.run
    monkeypatch.setattr(engine, "run", lambda grid, **kw: runs.append(grid) or real(grid, **kw))
    pj.atlas(PN[:2], DP[:2], 0.1, workers=1)
    pj.atlas(None, None, None, axes={"slope": [0.008, 0.009]}, walker=SimplestWalker())
    assert [type(g).__name__ for g in runs] == ["_CycleAtlas", "_GaitWalk"]
    assert all(isinstance(g, engine.GridRun) for g in runs)
    assert runs[0].signature() != runs[1].signature()


# --- damage found in bounded time, one OS lock, no folder removed ---------------------------
def _flip_cases(store, bits, sig):
    """Open a copy of ``store`` with each bit in ``bits`` flipped, each under a 5 s alarm:
    (accepted, hung) counts; every refusal is one line naming the file, the lock let go."""
    import signal

    raw = store.read_bytes()
    case = store.with_name("case.nc")
    accepted = hung = 0

    def alarm(*_):
        raise TimeoutError

    old = signal.signal(signal.SIGALRM, alarm)
    try:
        for bit in bits:
            data = bytearray(raw)
            data[bit // 8] ^= 1 << (bit % 8)
            case.write_bytes(bytes(data))
            signal.setitimer(signal.ITIMER_REAL, 5.0)
            try:
                s = AtlasStore(case, sig)
                accepted += s.open() is not None
            except ParameterError as exc:
                assert "\n" not in str(exc) and str(case) in str(exc)
                assert "damaged" in str(exc) or "not a pamjoint atlas store" in str(exc)
            except TimeoutError:
                hung += 1
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            assert not case.with_name("case.nc.lock").exists()
    finally:
        signal.signal(signal.SIGALRM, old)
    return accepted, hung


def _small_store(tmp_path):
    store = tmp_path / "small.nc"
    ds = pj.atlas(PN[:3], DP[:2], 0.1, store=store)
    return store, ds.attrs["signature"]


@pytest.mark.parametrize("n", [3000, pytest.param(None, marks=pytest.mark.slow)])
def test_any_flipped_bit_of_a_finished_store_is_refused_in_bounded_time(tmp_path, n):
    """3000 sampled bits (the slow run: one bit of every byte, its place in the byte
    turning with the byte's offset) of a small finished store, each flipped alone: 0
    accepted, 0 hangs (a bit in an attribute, in the padding, in the checksum itself
    counts as much as one in the data)."""
    import random

    store, sig = _small_store(tmp_path)
    size = store.stat().st_size
    if n is None:
        bits = [8 * i + i % 8 for i in range(size)]
    else:
        bits = random.Random(0).sample(range(8 * size), n)
    assert _flip_cases(store, bits, sig) == (0, 0)


def test_a_damaged_store_is_one_line_at_the_command_line_and_lets_go(tmp_path):
    store = tmp_path / "a.nc"
    args = ["atlas", "--p-nominal", "1e5:3e5:3", "--delta-p", "2e4:1e5:2", "--width", "0.1",
            "-o", str(store), "--quiet"]  # fmt: skip
    assert CliRunner().invoke(main, args).exit_code == 0
    raw = bytearray(store.read_bytes())
    raw[len(raw) // 2] ^= 0x01
    store.write_bytes(bytes(raw))
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 2 and res.stderr.count("\n") == 1
    assert "damaged atlas store" in res.stderr and str(store) in res.stderr
    assert not (tmp_path / "a.nc.lock").exists()


@pytest.mark.slow  # 6 s: writers in new processes
def test_the_lock_of_a_dead_writer_goes_to_one_waiter_at_a_time(tmp_path):
    """10 races: a writer dies holding the lock; three waiters start at once, on a loaded
    machine (every file removal paused 30 ms). Each takes the lock in turn, never two at
    once (each logs its stay; the stays never overlap)."""
    import signal
    import time
    from pathlib import Path

    from pamjoint.atlas.store import _Lock

    def child(store, log, dead=False):
        pid = os.fork()
        if pid:
            return pid
        try:
            unlink = Path.unlink
            Path.unlink = lambda self, *a, **kw: time.sleep(0.03) or unlink(self, *a, **kw)
            lock = _Lock(store.with_name(store.name + ".lock"))
            lock.acquire(store, wait=True)
            if dead:
                os.kill(os.getpid(), signal.SIGKILL)  # dies holding it
            with open(log, "a") as fh:
                fh.write(f"in {os.getpid()}\n")
                fh.flush()
                time.sleep(0.02)
                fh.write(f"out {os.getpid()}\n")
            lock.release()
        finally:
            os._exit(0)

    for k in range(10):
        store, log = tmp_path / f"r{k}.nc", tmp_path / f"r{k}.log"
        os.waitpid(child(store, log, dead=True), 0)
        assert (tmp_path / f"r{k}.nc.lock").exists()  # left behind by the dead writer
        for pid in [child(store, log) for _ in range(3)]:
            os.waitpid(pid, 0)
        lines = log.read_text().split()
        assert lines[0::2] == ["in", "out"] * 3, (k, lines)


def test_overwrite_never_removes_a_folder_it_did_not_write(tmp_path):
    """A folder at the store path (.nc or .zarr) and a chunk folder holding a user's file
    are refused even with --overwrite; nothing in them is touched."""
    base = ["atlas", "--p-nominal", "1e5:3e5:3", "--delta-p", "2e4:1e5:2", "--width", "0.1",
            "--quiet", "--overwrite"]  # fmt: skip
    mine = tmp_path / "mine.nc"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    res = CliRunner().invoke(main, [*base, "-o", str(mine)])
    assert res.exit_code == 2 and "never replaces a folder" in res.stderr
    assert (mine / "notes.txt").read_text() == "keep"
    partial = tmp_path / "b.nc.partial"
    partial.mkdir()
    (partial / "manifest.json").write_text('{"signature": "another"}')
    (partial / "data.csv").write_text("keep")
    res = CliRunner().invoke(main, [*base, "-o", str(tmp_path / "b.nc")])
    assert res.exit_code == 2 and "holds files pamjoint did not write" in res.stderr
    assert (partial / "data.csv").read_text() == "keep"
