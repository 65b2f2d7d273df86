"""Read and write queries of the HTTP service, on a session or connection the caller owns
(never committed).

The reads behind the API's resources take a :data:`Reader`: the API's read routes run them on
a bare connection (no ORM session: half the per-request overhead of a session), the write
routes on their session. Their statements are built once (bound parameters, expanding ``IN``
lists), because building a ``select()`` costs more than executing it from the compiled cache.
"""

from __future__ import annotations

from typing import Any, TypeAlias

from sqlalchemy import Connection, Row, Select
from sqlalchemy.orm import Session

Reader: TypeAlias = Session | Connection
"""Where a read query runs: an ORM session or a Core connection (both ``execute`` it)."""

AnyRow: TypeAlias = Row[*tuple[Any, ...]]
"""A result row of any columns (read by column name)."""

AnySelect: TypeAlias = Select[*tuple[Any, ...]]
"""A ``select()`` of any columns."""
