"""FMU archives are checked before extraction (issue 10, point 5): total unpacked size and member count against
documented, overridable limits named in the message, and member names that would land outside the extraction
folder (absolute paths, '..': zip-slip) refused. The default cap is 256 MB (a 1 GB zip bomb was
extracted under the old 4 GB); a member packed more than 200 times, a symbolic link, or a member that unpacks
to more than it declares is refused; extraction counts the bytes it writes against the cap, and a refused
archive leaves nothing behind. The archives are written by the tests (small ones: the caps are lowered)."""
from __future__ import annotations

import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np
import pytest

from quadflow.blocks.core.errors import FMUError
from quadflow.fmu.block import FMU
from quadflow.fmu.info import MAX_MEMBERS, MAX_UNPACKED_MB, read_fmu


def with_members(src: Path, dst: Path, members: dict[str, bytes]) -> Path:
    """A copy of the FMU ``src`` with extra members (names written as given, unchecked)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            zout.writestr(item, zin.read(item.filename))
        for name, data in members.items():
            zout.writestr(zipfile.ZipInfo(name), data, compress_type=zipfile.ZIP_DEFLATED)
    return dst


def test_defaults_are_documented():
    assert (MAX_UNPACKED_MB, MAX_MEMBERS) == (256, 20000)
    params = {p.name: p for p in FMU.params}
    assert params["max_unpacked_mb"].default == 256 and params["max_members"].default == 20000
    import quadflow.fmu.block as fb
    assert "MB (default 256)" in fb.__doc__ and "(default 20000)" in fb.__doc__
    assert "200 times" in fb.__doc__ and "symbolic link" in fb.__doc__


@pytest.mark.parametrize("key", ["lag2", "lag3"])
def test_unpacked_size_over_the_limit_is_refused_before_extraction(fmus, tmp_path, key, extracted):
    noise = np.random.default_rng(1).bytes(3_000_000)           # incompressible: no zip bomb, just large
    big = with_members(fmus[key], tmp_path / "big.fmu", {"resources/noise.bin": noise})
    with pytest.raises(FMUError, match=r"FMU .*big.fmu: the archive unpacks to 3\.\d+ MB, over the limit of 2 MB "
                                       r"\(parameter 'max_unpacked_mb', default 256\)"):
        FMU(name="p", file=str(big), max_unpacked_mb=2)
    blk = FMU(name="p", file=str(big), max_unpacked_mb=4)       # overridable both ways
    blk.start()
    blk.finish()
    assert len(extracted) == 1                                  # only the accepted one was extracted


@pytest.mark.parametrize("key", ["lag2", "lag3"])
def test_member_count_over_the_limit_is_refused(fmus, tmp_path, key, extracted):
    many = with_members(fmus[key], tmp_path / "many.fmu", {f"resources/f{k}.txt": b"x" for k in range(60)})
    with pytest.raises(FMUError, match=r"the archive has \d+ members, over the limit of 50 "
                                       r"\(parameter 'max_members', default 20000\)"):
        FMU(name="p", file=str(many), max_members=50)
    FMU(name="p", file=str(many), max_members=100)
    assert extracted == []


@pytest.mark.parametrize("name", ["../evil.txt", "/tmp/evil.txt", "resources/../../evil.txt", "C:/evil.txt",
                                  "resources\\..\\..\\evil.txt"])
def test_zip_slip_members_are_refused(fmus, tmp_path, name, extracted):
    bad = with_members(fmus["lag2"], tmp_path / "slip.fmu", {name: b"owned"})
    with pytest.raises(FMUError, match=r"archive member .* would be written outside the extraction folder "
                                       r"\(an absolute path or '\.\.'\); refused"):
        FMU(name="p", file=str(bad))
    with pytest.raises(FMUError, match="outside the extraction folder"):
        read_fmu(bad)
    assert extracted == [] and not (tmp_path.parent / "evil.txt").exists()


def test_the_archive_is_checked_again_at_extraction(fmus, tmp_path, extracted):
    """An FMU replaced between loading the diagram and the run is checked again before it is unpacked."""
    path = tmp_path / "plant.fmu"
    path.write_bytes(fmus["lag2"].read_bytes())
    blk = FMU(name="p", file=str(path))
    with_members(fmus["lag2"], tmp_path / "evil.fmu", {"../evil.txt": b"owned"}).replace(path)
    with pytest.raises(FMUError, match="outside the extraction folder"):
        blk.start()
    assert len(extracted) == 1 and not extracted[0].exists()     # the folder was made, then removed
    assert not (extracted[0].parent / "evil.txt").exists()


def test_cli_fmu_info_refuses_with_exit_2(fmus, tmp_path, capsys):
    from quadflow.runner.cli import main
    bad = with_members(fmus["lag3"], tmp_path / "slip.fmu", {"../evil.txt": b"owned"})
    assert main(["fmu", "info", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "would be written outside the extraction folder" in err and "Traceback" not in err


@pytest.mark.parametrize("key", ["lag2", "lag3"])
def test_a_zip_bomb_is_refused_before_extraction(fmus, tmp_path, key, extracted):
    """3 MB of zeros pack to a few kB: more than 200 times, refused whatever the size cap."""
    bomb = with_members(fmus[key], tmp_path / "bomb.fmu", {"resources/zeros.bin": bytes(3_000_000)})
    assert bomb.stat().st_size < 100_000
    with pytest.raises(FMUError, match=r"archive member 'resources/zeros.bin' unpacks to 3 MB from \d+ bytes, "
                                       r"more than 200 times its packed size \(a zip bomb\?\); refused"):
        FMU(name="p", file=str(bomb), max_unpacked_mb=1000)
    small = with_members(fmus[key], tmp_path / "small.fmu", {"resources/zeros.bin": bytes(500_000)})
    blk = FMU(name="p", file=str(small))                        # small members may pack well
    blk.start()
    blk.finish()
    assert len(extracted) == 1 and not extracted[0].exists()


def _lying_zip(src: Path, dst: Path, name: str, actual: bytes, declared: int) -> Path:
    """A copy of ``src`` plus a last member ``name`` whose deflate stream holds ``actual`` while both its headers
    declare ``declared`` bytes (with the CRC of those)."""
    with_members(src, dst, {name: actual})
    raw = bytearray(dst.read_bytes())
    with zipfile.ZipFile(dst) as zf:
        off = zf.getinfo(name).header_offset
    crc = zlib.crc32(actual[:declared])
    assert raw[off:off + 4] == b"PK\x03\x04"
    struct.pack_into("<I", raw, off + 14, crc)                          # local header: CRC-32
    struct.pack_into("<I", raw, off + 22, declared)                     # local header: uncompressed size
    pos = raw.rfind(b"PK\x01\x02")                                       # the last central directory entry
    n, = struct.unpack("<H", raw[pos + 28:pos + 30])
    assert bytes(raw[pos + 46:pos + 46 + n]) == name.encode()
    struct.pack_into("<I", raw, pos + 16, crc)
    struct.pack_into("<I", raw, pos + 24, declared)
    dst.write_bytes(bytes(raw))
    return dst


@pytest.mark.parametrize("key", ["lag2", "lag3"])
def test_a_member_never_unpacks_past_its_declared_size(fmus, tmp_path, key, monkeypatch):
    """The headers say 1000 bytes, the stream holds 3 MB: what is written stops at the 1000 checked bytes."""
    import quadflow.fmu.info as fi
    liar = _lying_zip(fmus[key], tmp_path / "liar.fmu", "resources/liar.bin", bytes(3_000_000), 1000)
    with zipfile.ZipFile(liar) as zf:
        assert zf.getinfo("resources/liar.bin").file_size == 1000
    dest = tmp_path / "x"
    dest.mkdir()
    fi.extract_archive(liar, dest, max_unpacked_mb=1)
    assert (dest / "resources" / "liar.bin").stat().st_size == 1000


def test_extraction_counts_the_bytes_it_writes(fmus, tmp_path, monkeypatch):
    """With the declared sizes not checked (an archive changed after the check), the bytes written still stop
    at the cap, and the folder is emptied."""
    import quadflow.fmu.info as fi
    noise = np.random.default_rng(3).bytes(3_000_000)
    big = with_members(fmus["lag2"], tmp_path / "big.fmu", {"resources/noise.bin": noise})
    monkeypatch.setattr(fi, "check_archive", lambda *a, **k: None)
    dest = tmp_path / "x"
    dest.mkdir()
    with pytest.raises(FMUError, match=r"the archive unpacks to more than 2\.\d+ MB, over the limit of 2 MB"):
        fi.extract_archive(big, dest, max_unpacked_mb=2)
    assert list(dest.iterdir()) == []


@pytest.mark.parametrize("mode", [0o120777, 0o020666, 0o010644])
def test_links_and_devices_are_refused(fmus, tmp_path, mode, extracted):
    bad = tmp_path / "link.fmu"
    with_members(fmus["lag3"], bad, {})
    with zipfile.ZipFile(bad, "a") as zf:
        zi = zipfile.ZipInfo("resources/link")
        zi.external_attr = mode << 16
        zf.writestr(zi, "/etc/passwd")
    what = "a symbolic link" if mode == 0o120777 else "not a regular file or folder"
    with pytest.raises(FMUError, match=f"archive member 'resources/link' is {what}; refused"):
        FMU(name="p", file=str(bad))
    assert extracted == []


def test_a_nul_in_a_member_name_is_refused(fmus, tmp_path):
    from quadflow.fmu.info import check_archive
    zi = zipfile.ZipInfo("resources/a")
    zi.filename = "resources/a\x00b"
    with pytest.raises(FMUError, match="outside the extraction folder"):
        check_archive(tmp_path / "x.fmu", [zi])
