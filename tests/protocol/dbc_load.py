"""Loads a DBC with canmatrix for the cross-checks (canmatrix_crosscheck.py,
j1939_canmatrix_check.py): canmatrix logs what it cannot read instead of failing, so every log
record of WARNING or above and any text it prints while loading is a failure."""
import contextlib
import io
import logging

import canmatrix.formats


def load_dbc(path, fail):
    """The one database in the DBC at `path`; each problem goes to fail(text)."""
    records = []

    class Collect(logging.Handler):
        def emit(self, record):
            records.append(record)

    handler = Collect(level=logging.WARNING)
    logging.getLogger().addHandler(handler)
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        dbs = canmatrix.formats.loadp(path)
    logging.getLogger().removeHandler(handler)
    for r in records:
        fail("canmatrix %s: %s" % (r.levelname, r.getMessage()))
    if out.getvalue().strip():
        fail("canmatrix printed while loading: %r" % out.getvalue()[:500])
    if len(dbs) != 1:
        fail("expected one database, got %d" % len(dbs))
    return list(dbs.values())[0]
