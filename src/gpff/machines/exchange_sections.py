"""The section of a real machine reached through request/measurement files: ``[machine] kind = "file-exchange"``.

:mod:`gpff.machines.registry` registers it and re-exports it.
"""

from __future__ import annotations

from pathlib import Path, PurePath, PurePosixPath
from typing import Annotated, Literal

from pydantic import AfterValidator, Field

from gpff.campaign.schema_base import ConfigError, Positive, Text, key_field
from gpff.machines.sections import CAMPAIGN_FILES, MachineConfig

__all__ = ["FileExchangeMachineConfig"]


def _folder(value: str) -> str:
    """An outbox/inbox path: printable, and (relative) a folder inside the campaign directory, not its files."""
    bad = [c for c in value if ord(c) < 32 or ord(c) == 127]
    if bad:
        raise ValueError(
            f"must be a folder name without control characters, got {value!r} (holds {bad[0]!r}); "
            "a NUL or line break cannot be part of a path"
        )
    path = PurePath(value)
    if path.is_absolute():
        return value
    parts = [p for p in PurePosixPath(value.replace("\\", "/")).parts if p != "."]
    if not parts:
        raise ValueError(
            f"= {value!r} is the campaign directory itself; name a folder inside it (e.g. 'outbox') or an absolute path"
        )
    if ".." in parts:
        raise ValueError(
            f"= {value!r} leaves the campaign directory; a relative folder must lie inside it "
            "(give a folder elsewhere as an absolute path)"
        )
    if parts[0] in CAMPAIGN_FILES:
        raise ValueError(
            f"= {value!r} is one of the campaign's own files ({', '.join(CAMPAIGN_FILES)}); name a folder of its own"
        )
    return value


class FileExchangeMachineConfig(MachineConfig):
    """``kind = "file-exchange"``: a real machine reached through files.

    ``gpff campaign next`` writes a request (position, reference, feedforward)
    into ``outbox``; the machine's measured error comes back through ``inbox``
    and ``gpff campaign ingest``.
    """

    kind: Literal["file-exchange"] = key_field("file-exchange", "a real machine through request/measurement files")
    outbox: Annotated[Text, Field(min_length=1), AfterValidator(_folder)] = key_field(
        "outbox",
        "folder of the request files: relative to the campaign directory (a folder inside it), or absolute "
        "(a folder shared with the machine, or by several campaigns); may equal inbox",
    )
    inbox: Annotated[Text, Field(min_length=1), AfterValidator(_folder)] = key_field(
        "inbox", "folder of the measured files: relative to the campaign directory (inside it), or absolute"
    )
    format: Literal[".npz", ".mat", ".csv"] = key_field(".npz", "file format of requests and measurements")
    error_unit: Literal["m", "mm", "um", "nm"] = key_field(
        "m", "unit of the measured error; every measured file must declare it in its `unit` field"
    )
    max_error: Positive | None = key_field(
        None,
        "a measurement whose peak |error| (over every axis) is larger is refused (a unit or scaling mistake)",
        unit="m",
        default_text="reference.distance (the longest axis')",
    )

    def check_directory(self, directory: str | Path) -> None:
        """Refuse an outbox or inbox that is the campaign ``directory`` itself or one of its own files.

        Called when the campaign directory is known (``gpff campaign init``); the parse
        refuses the same for relative paths already. Raises :class:`ConfigError` naming the key.
        """
        root = Path(directory).resolve()
        own = {root, *(root / name for name in CAMPAIGN_FILES)}
        for key in ("outbox", "inbox"):
            folder = (root / getattr(self, key)).resolve()
            if folder in own or any(parent in own - {root} for parent in folder.parents):
                what = "the campaign directory" if folder == root else "one of the campaign's own files"
                raise ConfigError(
                    f"machine.{key} = {getattr(self, key)!r} is {what} ({folder}); name a folder of its own, "
                    f"e.g. {key!r}"
                )

    @property
    def file_format(self) -> str:
        """The file format (``format`` in the file)."""
        return self.format

    def describe(self) -> str:
        """One line for reports: the kind and what it is."""
        return "file-exchange (real machine through request/measurement files)"
