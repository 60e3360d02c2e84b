"""The FMU extraction cache (orchestrator.fmu_cache): an archive is extracted once per content and reused,
an entry is used only when it holds exactly the archive's files (no link, nothing changed), an unsafe
cache folder is not used, two extractions at once both succeed, old entries are removed."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from orchestrator import fmu_cache
from orchestrator.fmu import FmuArchive, check_entries, extract_entries, sha256_file


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    root = tmp_path / "cache"
    monkeypatch.setenv(fmu_cache.ENV, str(root))
    return root


def files_of(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def archive_files(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as zf:
        return {i.filename: zf.read(i) for i in zf.infolist() if not i.is_dir()}


def test_an_archive_is_extracted_once_per_content_and_stays_after_close(cache, blocks):
    path = blocks["CIntegrator"]
    first = FmuArchive(path)
    stamp = {p: p.stat().st_mtime_ns for p in first.unzip_dir.rglob("*")}
    first.close()
    second = FmuArchive(path)
    assert first.cached and second.cached and second.unzip_dir == first.unzip_dir == cache / sha256_file(path)
    assert {p: p.stat().st_mtime_ns for p in second.unzip_dir.rglob("*")} == stamp  # not extracted again
    assert files_of(second.unzip_dir) == archive_files(path)
    assert (cache.stat().st_mode & 0o777) == 0o700 and (second.unzip_dir.stat().st_mode & 0o777) == 0o700


def test_a_changed_or_extra_file_makes_the_entry_extracted_again(cache, blocks):
    path = blocks["CIntegrator"]
    entry = FmuArchive(path).unzip_dir
    md = entry / "modelDescription.xml"
    md.write_bytes(md.read_bytes().replace(b"<", b"[", 1))  # same size, other content
    assert files_of(FmuArchive(path).unzip_dir) == archive_files(path)
    (entry / "resources").mkdir(exist_ok=True)
    (entry / "resources" / "planted.txt").write_text("not in the archive")
    assert files_of(FmuArchive(path).unzip_dir) == archive_files(path)
    (entry / "modelDescription.xml").unlink()  # a file missing
    assert files_of(FmuArchive(path).unzip_dir) == archive_files(path)


def test_a_link_anywhere_in_an_entry_is_never_followed(cache, blocks, tmp_path):
    path = blocks["CIntegrator"]
    entry = FmuArchive(path).unzip_dir
    elsewhere = tmp_path / "elsewhere"
    shutil.copytree(entry / "binaries", elsewhere)  # the same files, behind a link
    shutil.rmtree(entry / "binaries")
    (entry / "binaries").symlink_to(elsewhere, target_is_directory=True)
    again = FmuArchive(path)
    assert not (again.unzip_dir / "binaries").is_symlink() and files_of(again.unzip_dir) == archive_files(path)
    md = again.unzip_dir / "modelDescription.xml"
    (elsewhere / "md.xml").write_bytes(md.read_bytes())
    md.unlink()
    md.symlink_to(elsewhere / "md.xml")  # a file that is a link to the right content
    assert not (FmuArchive(path).unzip_dir / "modelDescription.xml").is_symlink()


def test_python_keeps_its_bytecode_in_an_entry(cache, blocks):
    """A Python FMU's modules compile once: their __pycache__ stays in the entry, which is still used."""
    path = blocks["MasterTestIntegrator"]
    code = ("import sys; from orchestrator.fmu import FmuArchive, open_instance; a = FmuArchive(sys.argv[1]); "
            "i = open_instance(a, 'x'); i.free(); print(a.unzip_dir)")  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONDONTWRITEBYTECODE", "PYTHONPYCACHEPREFIX")}
    run = [sys.executable, "-c", code, str(path)]
    entry = Path(subprocess.run(run, env=env, check=True, capture_output=True, text=True).stdout.split()[-1])
    compiled = sorted(entry.rglob("__pycache__/*.pyc"))
    assert compiled, "the slave's modules left no bytecode"
    stamp = [p.stat().st_mtime_ns for p in compiled]
    assert Path(subprocess.run(run, env=env, check=True, capture_output=True, text=True).stdout.split()[-1]) == entry
    assert [p.stat().st_mtime_ns for p in compiled] == stamp  # reused, not written again
    assert FmuArchive(path).unzip_dir == entry  # the extra __pycache__ folders do not spoil the entry


@pytest.mark.parametrize("unsafe", ["open to others", "a link"])
def test_an_unsafe_cache_folder_is_not_used(cache, blocks, tmp_path, unsafe):
    if unsafe == "open to others":
        cache.mkdir(mode=0o755)
        os.chmod(cache, 0o755)
    else:
        real = tmp_path / "real"
        real.mkdir(mode=0o700)
        cache.symlink_to(real, target_is_directory=True)
    archive = FmuArchive(blocks["CIntegrator"])
    assert not archive.cached and cache not in archive.unzip_dir.parents
    archive.close()
    assert not archive.unzip_dir.exists()


def test_the_cache_off_extracts_privately_and_removes_after(monkeypatch, blocks, tmp_path):
    monkeypatch.setenv(fmu_cache.ENV, "off")
    archive = FmuArchive(blocks["CIntegrator"], workdir=tmp_path)
    assert not archive.cached and archive.unzip_dir.parent == tmp_path
    archive.close()
    assert not archive.unzip_dir.exists()


def test_two_extractions_at_once_both_get_one_whole_entry(cache, blocks):
    """The second run's rename fails because the first one's entry is there: it uses that one."""
    path = blocks["CIntegrator"]
    root = fmu_cache.usable_root()
    sha = sha256_file(path)
    with zipfile.ZipFile(path) as zf:
        infos = check_entries(zf, path)

        def extract_late(folder: Path) -> None:
            extract_entries(zf, infos, folder, path)
            # meanwhile another run extracts the same archive and renames its folder into place first
            assert fmu_cache.cached_extraction(root, sha, infos, lambda f: extract_entries(zf, infos, f, path))

        entry = fmu_cache.cached_extraction(root, sha, infos, extract_late)
    assert entry == root / sha and files_of(entry) == archive_files(path)
    assert [p.name for p in root.iterdir()] == [sha]  # no temporary folder left


def test_entries_unused_for_a_month_and_stale_temporary_folders_are_removed(cache, blocks):
    root = fmu_cache.usable_root()
    old, recent, stale = root / ("0" * 64), root / ("1" * 64), root / ".tmp-killed"
    for folder in (old, recent, stale):
        folder.mkdir(mode=0o700)
    month, day = fmu_cache.MAX_AGE_DAYS * 86400, 86400
    os.utime(old, (time.time() - month - 60,) * 2)
    os.utime(recent, (time.time() - month + 3600,) * 2)
    os.utime(stale, (time.time() - day - 60,) * 2)
    FmuArchive(blocks["CIntegrator"])  # a new extraction applies the policy
    assert sorted(p.name for p in root.iterdir()) == sorted([recent.name, sha256_file(blocks["CIntegrator"])])
