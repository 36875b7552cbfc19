"""Every file the harness writes goes through `harness.core.atomic` (a temporary name, then
os.replace), so a process killed at any moment leaves no half-written file under a final name."""

from __future__ import annotations

import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "harness"

RAW_WRITES = re.compile(
    r"""open\([^)]*["'](?:w|a|x)b?\+?["']"""  # open(path, "w"), "wb", "a", ...
    r"|\.write_(?:text|bytes)\("
    r"|cv2\.imwrite\(|np\.save(?:z|z_compressed|txt)?\(|\.savefig\((?!buffer)"
    r"|shutil\.copy"
)
ALLOWED = {
    "core/atomic.py": "the atomic writer itself",
    "experiment/video.py": "streams video frames (mp4/webm encoders, png frame folders): its own partial-file handling",
}
ALLOWED_LINES = (
    "os.devnull",  # core/bullet.py silences PyBullet's banner
    "archive.open(member",  # worlds/recipe.py: a zip member in memory (the npz bytes, stored atomically)
)


def test_every_writer_goes_through_core_atomic():
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel in ALLOWED:
            continue
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if RAW_WRITES.search(line) and not any(ok in line for ok in ALLOWED_LINES):
                offenders.append(f"{rel}:{number}: {line.strip()}")
    assert not offenders, "write through harness.core.atomic instead:\n" + "\n".join(offenders)


def test_the_audit_sees_a_raw_write():
    assert RAW_WRITES.search('cv2.imwrite(str(tmp), image)')
    assert RAW_WRITES.search('with open(path, "w") as f:')
    assert RAW_WRITES.search("out.write_text(text)")
    assert not RAW_WRITES.search('with open(path, encoding="utf-8") as f:')
