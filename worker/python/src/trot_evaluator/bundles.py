"""Robot bundles by content hash: fetched from the coordinator once, checked against their
hash, unpacked into a cache folder on disk and loaded, then kept for every later task.

A bundle's hash is SHA-256 over its files sorted by path, each as (path length, path, content
length, content) with little-endian 64-bit lengths: trot's own (worker/src/pack.rs), so the
hash a task names is checked here. The cache holds one folder per hash, written beside and
renamed into place so that a folder named by a hash is always complete; a folder found there
(from an earlier process) is read back and re-hashed before it is trusted, and fetched again if
it does not match. A bundle refused for what it holds (its hash, its paths, its manifest) is
refused the same way every time, so the refusal is kept; a failed fetch is tried again by the
next task. The cache folder is this user's alone (mode 0700), as the Rust worker's.
"""

import hashlib
import logging
import os
import re
import shutil
import stat
import threading

from .robot import BundleError, Robot

log = logging.getLogger("trot_evaluator")

HASH = re.compile(r"[0-9a-f]{64}")


class FetchError(Exception):
    """The coordinator did not hand over the bundle (the message says why)."""


class CacheFolderError(Exception):
    """The cache folder cannot be this user's alone (a link, another user's)."""


def content_hash(files):
    """trot's content hash of a bundle's files, given as (path, bytes) pairs."""
    digest = hashlib.sha256()
    for path, content in sorted(files):
        encoded = path.encode()
        digest.update(len(encoded).to_bytes(8, "little"))
        digest.update(encoded)
        digest.update(len(content).to_bytes(8, "little"))
        digest.update(content)
    return digest.hexdigest()


def _check_path(path):
    parts = path.split("/")
    if not path or path.startswith("/") or any(p in ("", ".", "..") for p in parts):
        raise BundleError(f"bundle file path {path!r} is not relative to the bundle folder")


def _read_folder(folder):
    """The (path, bytes) pairs of an unpacked bundle; None if a link or anything but files and
    folders is there."""
    files = []
    for root, folders, names in os.walk(folder):
        for name in folders + names:
            if os.path.islink(os.path.join(root, name)):
                return None
        for name in names:
            full = os.path.join(root, name)
            if not stat.S_ISREG(os.lstat(full).st_mode):
                return None
            with open(full, "rb") as f:
                files.append((os.path.relpath(full, folder).replace(os.sep, "/"), f.read()))
    return files


class BundleCache:
    """Robots by bundle hash, unpacked under `folder`."""

    def __init__(self, folder):
        self.folder = os.path.abspath(folder)
        _make_private(self.folder)
        self._robots = {}
        self._locks = {}
        self._lock = threading.Lock()

    def robot(self, bundle_hash, fetch):
        """The robot of bundle `bundle_hash`, calling `fetch(hash)` for its (path, bytes) files
        if neither memory nor the cache folder holds it. Raises BundleError (kept: the same
        every time) or FetchError."""
        if not HASH.fullmatch(bundle_hash):
            raise BundleError(f"bundle hash {bundle_hash!r} is not 64 lowercase hex digits")
        with self._lock:
            lock = self._locks.setdefault(bundle_hash, threading.Lock())
        with lock:
            known = self._robots.get(bundle_hash)
            if known is None:
                try:
                    known = Robot.load(self._unpacked(bundle_hash, fetch))
                except BundleError as refusal:
                    known = refusal
                self._robots[bundle_hash] = known
        if isinstance(known, BundleError):
            raise known
        return known

    def _unpacked(self, bundle_hash, fetch):
        """The folder of bundle `bundle_hash`, fetched and unpacked unless already there."""
        folder = os.path.join(self.folder, bundle_hash)
        if os.path.isdir(folder) and not os.path.islink(folder):
            files = _read_folder(folder)
            if files is not None and content_hash(files) == bundle_hash:
                log.info("bundle %s found in the cache", bundle_hash)
                return folder
            log.warning("bundle %s in the cache is damaged: fetching it again", bundle_hash)
        files = fetch(bundle_hash)
        for path, _ in files:
            _check_path(path)
        if len({path for path, _ in files}) != len(files):
            raise BundleError(f"bundle {bundle_hash} names a file twice")
        actual = content_hash(files)
        if actual != bundle_hash:
            raise BundleError(f"bundle content hash {actual} does not match {bundle_hash}")
        staging = os.path.join(self.folder, f".{bundle_hash}.{os.getpid()}.{threading.get_ident()}")
        shutil.rmtree(staging, ignore_errors=True)
        for path, content in files:
            target = os.path.join(staging, path)
            os.makedirs(os.path.dirname(target), exist_ok=True)
            with open(target, "wb") as f:
                f.write(content)
        if os.path.lexists(folder):
            _remove(folder)
        try:
            os.rename(staging, folder)
        except OSError:
            # Another process unpacked the same bundle first: its folder is as good.
            shutil.rmtree(staging, ignore_errors=True)
        log.info(
            "fetched bundle %s (%d files, %d bytes)",
            bundle_hash,
            len(files),
            sum(len(c) for _, c in files),
        )
        return folder


def _remove(path):
    if os.path.isdir(path) and not os.path.islink(path):
        shutil.rmtree(path)
    else:
        os.unlink(path)


def _make_private(folder):
    """Makes `folder` (mode 0700) if missing; refuses a link or another user's folder."""
    os.makedirs(folder, mode=0o700, exist_ok=True)
    info = os.lstat(folder)
    if stat.S_ISLNK(info.st_mode) or not stat.S_ISDIR(info.st_mode):
        raise CacheFolderError(f"the bundle cache {folder} is not a folder")
    if info.st_uid != os.getuid():
        raise CacheFolderError(f"the bundle cache {folder} belongs to another user")
    if info.st_mode & 0o077:
        os.chmod(folder, 0o700)
