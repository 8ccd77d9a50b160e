"""The campaign stores a case study keeps: resume or start anew, and the warnings a campaign raised.

A case study runs its learning phases as campaigns whose stores it keeps under its output folder
(``DIR/campaigns/…``), so that ``gpff campaign status/report`` work on them and a repeated run with
the same settings resumes them instead of relearning. Each stored configuration starts with a
comment line ``# gpff <case>: …`` that marks the store as an output of that case study; a folder
without that mark is never touched.
"""

from __future__ import annotations

import math
import shutil
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

from gpff.campaign.config import CampaignConfig, ConfigError, parse_config
from gpff.campaign.engine import Campaign
from gpff.campaign.store import STORE_NAME, Store

__all__ = ["basis_time_shift", "open_or_init", "run_keeping_warnings"]

#: Name (and format tag) under which a store keeps the warnings its campaign raised (Store.keep_derived);
#: the name dates from CS1, the first user, and stays so that existing stores keep their warnings.
_WARNINGS = ("gpff-cs1-warnings", "1")


def basis_time_shift(shift: float, ts: float) -> Literal["none", "half_sample"]:
    """``[basis] time_shift`` of a study's basis shift ``shift`` (s) at sampling time ``ts`` (s): 0 or ts/2 only."""
    if shift == 0.0:
        return "none"
    if math.isclose(shift, 0.5 * ts, rel_tol=1e-12, abs_tol=0.0):
        return "half_sample"
    raise ValueError(f"a campaign supports a basis time shift of 0 or ts/2 = {0.5 * ts:g} s only, got {shift:g} s")


def _stored_config(text: str) -> CampaignConfig | None:
    """The configuration a store recorded, None if it no longer validates."""
    try:
        return parse_config(text, stored=True)
    except ConfigError:
        return None


def open_or_init(directory: Path, config: CampaignConfig, header: str, case: str) -> Campaign:
    """Resume the campaign in ``directory`` if it has this configuration, else start it anew.

    ``header`` is the comment written above the stored configuration; it must start with
    ``"gpff <case>:"``. A folder whose store was not written by ``gpff <case>`` is never touched
    (ValueError); one written by an earlier run with other settings is replaced.
    """
    mark = f"# gpff {case}:"
    if not ("# " + header).startswith(mark):
        raise ValueError(f"the header of a gpff {case} store must start with 'gpff {case}:', got {header!r}")
    if directory.exists():
        stored = None
        if (directory / STORE_NAME).is_file():
            with Store.open(directory) as store:
                stored = store.meta().get("config")
        if stored is None or not stored.startswith(mark):
            raise ValueError(
                f"{directory} exists but is not a campaign written by gpff {case}; "
                "choose another --out folder or remove it"
            )
        if _stored_config(stored) == config:
            return Campaign.open(directory)
        shutil.rmtree(directory)  # an output of an earlier run with other settings
    return Campaign.init(directory, config, header=header)


def run_keeping_warnings(
    campaign: Campaign, machine: Any = None, progress: Callable[[Any, Any], None] | None = None
) -> tuple[str, ...]:
    """Run ``campaign`` to its end; the warnings it raised, with those kept from earlier runs, each once.

    The warnings are recorded while the campaign decides and learns (then raised again for the caller)
    and kept in the store after every trial, so that a resumed campaign, which decides nothing anew,
    still reports them. ``machine`` defaults to the campaign's own; ``progress(plan, record)`` is
    called after every trial.
    """
    store = campaign.store
    kept = [str(m) for m in store.derived(*_WARNINGS) or []]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")

        def messages() -> list[str]:
            return list(dict.fromkeys([*kept, *(str(w.message) for w in caught)]))

        def keep(plan: Any = None, record: Any = None) -> None:
            store.keep_derived(*_WARNINGS, store.state(), messages())
            if progress is not None and plan is not None:
                progress(plan, record)

        campaign.run(campaign.machine() if machine is None else machine, progress=keep)
        keep()
    for w in {str(w.message): w for w in caught}.values():
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return tuple(messages())
