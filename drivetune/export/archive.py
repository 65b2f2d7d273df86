"""Deterministic zip archives: the same files give the same bytes (fixed timestamps, order)."""

from __future__ import annotations

import io
import zipfile
from collections.abc import Mapping

#: The earliest date a zip entry can carry: every entry gets it, so archives are reproducible.
ZIP_TIME = (1980, 1, 1, 0, 0, 0)


def zip_files(files: Mapping[str, str]) -> bytes:
    """A deflated zip of ``files`` (archive path -> UTF-8 text), entries in the given order."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, text in files.items():
            info = zipfile.ZipInfo(name, date_time=ZIP_TIME)
            info.external_attr = 0o644 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, text)
    return buffer.getvalue()
