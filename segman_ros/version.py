"""What code a process runs: the package version (its metadata, else package.xml) and the git
commit of the source tree when it is a checkout. Bags record both."""
from __future__ import annotations

import re
import subprocess
from functools import lru_cache
from pathlib import Path

PACKAGE = "segman_ros"
SOURCE_ROOT = Path(__file__).resolve().parents[1]


@lru_cache(maxsize=None)
def package_version() -> str:
    """The installed distribution's version; from package.xml when not installed; "unknown"."""
    from importlib import metadata
    try:
        return metadata.version(PACKAGE)
    except metadata.PackageNotFoundError:
        pass
    try:
        text = (SOURCE_ROOT / "package.xml").read_text()
    except OSError:
        return "unknown"
    m = re.search(r"<version>\s*([^<\s]+)\s*</version>", text)
    return m.group(1) if m else "unknown"


@lru_cache(maxsize=None)
def git_commit() -> str:
    """The commit of the source tree (``+dirty`` when tracked files differ); "" when the
    package does not run from a git checkout or git is missing."""
    if not (SOURCE_ROOT / ".git").exists():
        return ""
    try:
        def git(*args: str) -> str:
            return subprocess.run(["git", "-C", str(SOURCE_ROOT), *args], capture_output=True, text=True,
                                  timeout=5, check=True).stdout.strip()
        commit = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return ""
    return commit + ("+dirty" if dirty else "")
