"""Counting XLA compilations (JAX's public monitoring events), for tests of program reuse."""

import contextlib

import jax

_active: list[list[str]] = []


def _listener(event, duration, **kw):
    if event.endswith("backend_compile_duration"):
        for log in _active:
            log.append(kw.get("fun_name", "?"))


jax.monitoring.register_event_duration_secs_listener(_listener)


@contextlib.contextmanager
def count_compiles():
    """Yields a list that collects the name of every program compiled inside the block."""
    log: list[str] = []
    _active.append(log)
    try:
        yield log
    finally:
        _active.remove(log)
