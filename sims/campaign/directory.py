"""A campaign's directory: its lock, its result store and the checks that it holds this campaign.

One campaign per directory: ``DIR/campaign.lock`` (an exclusive ``flock``, holding the holder's
pid, :mod:`sims.recording.lock`) is taken before the state is read, and a second campaign on
``DIR`` is refused in one line naming the first one's pid. The manifest (``DIR/manifest.json``,
:class:`~sims.campaign.store.ResultStore`) holds the config, its digest and the spec's digest;
:func:`check_manifest` refuses a directory that holds another campaign, an edited config or a
changed spec, so that a resumed campaign only ever reuses its own results.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Final

from sims.campaign.config import CampaignConfig, CampaignError
from sims.campaign.store import ResultStore, StateError, sha256_json
from sims.recording.lock import acquire_lock

__all__ = ["STATE_FOLDERS", "campaign_lock", "check_manifest", "lock_directory", "open_store"]

#: The folders of a campaign's state; each must stay inside the directory (no symlink out of it).
STATE_FOLDERS: Final = ("results", "recordings", "estimate", "trial")


def _finished_any(store: ResultStore) -> bool:
    return any(e.get("status") == "ok" for e in store.manifest["tasks"].values())


def check_manifest(store: ResultStore, config: CampaignConfig, spec_digest: str, resume: bool) -> None:
    """Refuse a directory that holds another campaign, or one whose recorded config cannot be trusted."""
    manifest = store.manifest
    path = store.manifest_path
    existing = manifest.get("config")
    if existing is None:
        if manifest["tasks"] or path.exists():
            raise CampaignError(
                f"{path}: has no config, so which campaign its results belong to is unknown; "
                f"start over in a new or empty directory (or delete {store.directory})"
            )
        return
    if not resume:
        if not _finished_any(store):
            raise CampaignError(
                f"{store.directory}: holds a campaign that never finished an episode; to start over delete "
                f"{store.directory} (or choose another directory), or pass --resume to continue it"
            )
        raise CampaignError(f"{store.directory}: already holds a campaign; pass --resume to continue it")
    if not isinstance(existing, dict) or manifest.get("config_sha256") != sha256_json(existing):
        raise CampaignError(
            f"{path}: its config does not match its digest (edited?); the results cannot be trusted: start over"
        )
    mine = config.as_dict()
    diff = sorted(k for k in set(existing) | set(mine) if existing.get(k) != mine.get(k))
    if diff:
        raise CampaignError(f"{store.directory}: cannot resume with a different config (differs in {', '.join(diff)})")
    if manifest.get("spec_sha256") != spec_digest:
        raise CampaignError(
            f"{store.directory}: the spec file changed since the campaign started (its digest differs); "
            "resume with the same spec, or start over"
        )


def open_store(out: Path) -> ResultStore:
    """The directory's result store, its state folders (:data:`STATE_FOLDERS`) checked to stay inside it."""
    try:
        store = ResultStore(out)
        for part in STATE_FOLDERS:
            store.check_inside(out / part)
    except StateError as exc:
        raise CampaignError(str(exc)) from None
    return store


def campaign_lock(out: Path) -> Path:
    """The lock file of a campaign directory: ``DIR/campaign.lock`` (gone when no campaign runs there)."""
    return out / "campaign.lock"


def lock_directory(out: Path) -> int:
    """Take the campaign directory's exclusive lock; a second campaign on ``out`` is refused naming the first's pid."""
    lock = campaign_lock(out)
    if lock.is_symlink():
        raise CampaignError(f"{lock}: is a symlink (to {os.readlink(lock)}); a campaign keeps its state inside {out}")
    try:
        return acquire_lock(
            lock,
            error=CampaignError,
            refusal=f"{out}: another campaign (pid {{pid}}) is running in this directory; "
            "wait for it to end or choose another directory",
        )
    except OSError as exc:
        raise CampaignError(f"{lock}: cannot create the campaign lock ({exc.strerror or exc})") from None
