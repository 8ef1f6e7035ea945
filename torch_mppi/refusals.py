"""What Hydra refuses while it composes ``conf/``, said the way the app says its own refusals.

An unknown key (``controller.num_sample=256``), an unknown group or group option (``controler=cem``,
``controller=cemm``), a value of the wrong type (``controller.num_samples=abc``) and an override that does not
parse are refused in one line that names the override as it was typed and the closest valid names (difflib),
with exit code 2, as :func:`torch_mppi.build.build`'s range checks are::

    config error: controller.num_sample=256 is not accepted: controller (MPPIConfig) has no key 'num_sample';
    did you mean controller.num_samples=256?

(one line, folded here).

Hydra prints its errors itself, with a note about ``HYDRA_FULL_ERROR`` after them, unless that variable is set;
then it raises them. :func:`reported` sets it while the app runs and reports what comes out: a composition
error in one line (exit 2); any other of Hydra's compact errors, such as a sweep's note of a refused job, as its
message alone (exit 1); anything else with its whole traceback, as ``HYDRA_FULL_ERROR=1`` gives. Where the
variable is already set to 1, Hydra's own reporting is left as it is.
"""

from __future__ import annotations

import difflib
import os
import re
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import fields, is_dataclass
from pathlib import Path

from hydra.errors import (
    CompactHydraException,
    ConfigCompositionException,
    MissingConfigException,
    OverrideParseException,
)
from omegaconf.errors import ConfigAttributeError, ConfigKeyError, OmegaConfBaseException, ValidationError

FULL_ERROR = "HYDRA_FULL_ERROR"


def _line(message: str) -> str:
    return "config error: " + " ".join(message.split())


def closest(name: str, candidates: Sequence[str], n: int = 3) -> list[str]:
    """The valid names nearest to a misspelled ``name`` (difflib's ratio of at least 0.6), best first."""
    return difflib.get_close_matches(name, list(dict.fromkeys(candidates)), n=n, cutoff=0.6)


def groups(conf_dir: Path) -> list[str]:
    """The config groups of ``conf_dir`` (its folders)."""
    return sorted(p.name for p in Path(conf_dir).iterdir() if p.is_dir() and not p.name.startswith((".", "_")))


def overrides_of(argv: Sequence[str]) -> list[str]:
    """The ``key=value`` overrides among the app's arguments (Hydra's flags left out)."""
    return [a for a in argv if "=" in a and not a.startswith("-")]


def _key(override: str) -> str:
    return override.split("=", 1)[0].lstrip("+~").split("@", 1)[0]


def typed(key: str, argv: Sequence[str]) -> str | None:
    """The override of ``key`` as it was typed (the last one, as Hydra applies them in order), or None."""
    found = [o for o in overrides_of(argv) if _key(o) == key]
    return found[-1] if found else None


def _did_you_mean(near: Sequence[str]) -> str:
    return f"did you mean {' or '.join(near)}?" if near else ""


def _unknown_key(cause: OmegaConfBaseException, argv: Sequence[str], conf_dir: Path) -> str:
    full, name, schema = str(cause.full_key), str(cause.key), cause.object_type
    prefix = full[: len(full) - len(name)]  # "controller." (empty at the top level)
    known = [f.name for f in fields(schema)] if is_dataclass(schema) else []
    shown = typed(full, argv) or full
    value = shown.split("=", 1)[1] if "=" in shown else None
    near = closest(name, known + (groups(conf_dir) if not prefix else []))
    suggestions = [f"{prefix}{n}" + (f"={value}" if value is not None else "") for n in near]
    if prefix:
        what = f"{prefix[:-1]} ({getattr(schema, '__name__', schema)}) has no key {name!r}"
    else:
        what = f"the config has no key or group {name!r}"
    tail = _did_you_mean(suggestions) or f"its keys: {', '.join(known)}"
    return _line(f"{shown} is not accepted: {what}; {tail}")


def _missing_option(err: MissingConfigException, argv: Sequence[str], conf_dir: Path) -> str:
    group, _, option = str(err.missing_cfg_file or "").rpartition("/")
    if not group:
        return _line(str(err).split("\n", 1)[0])
    shown = typed(group, argv) or f"{group}={option}"
    options = list(err.options or [])
    if not options:  # the group itself does not exist
        near = closest(group, groups(conf_dir))
        tail = _did_you_mean([f"{n}={option}" for n in near]) or f"the groups: {', '.join(groups(conf_dir))}"
        return _line(f"{shown} is not accepted: there is no group {group!r}; {tail}")
    near = closest(option, options)
    hint = _did_you_mean([f"{group}={n}" for n in near])
    return _line(f"{shown} is not accepted: {group} has no option {option!r}; {hint} (its options: "
                 f"{', '.join(options)})")  # fmt: skip


def _unparsed(err: OverrideParseException, argv: Sequence[str]) -> str:
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create()
    for override in overrides_of(argv):
        try:
            parser.parse_overrides([override])
        except OverrideParseException:
            return _line(f"{override} is not accepted: it does not parse as an override ({err})")
    return _line(f"an override does not parse: {err}")


def refusal(err: BaseException, argv: Sequence[str], conf_dir: Path) -> str | None:
    """One line for an error of Hydra's composing ``conf/`` with the overrides ``argv``; None for any other."""
    if isinstance(err, MissingConfigException):
        return _missing_option(err, argv, conf_dir)
    if isinstance(err, OverrideParseException):
        return _unparsed(err, argv)
    if not isinstance(err, ConfigCompositionException):
        return None
    twice = re.match(r"(\w+) appears more than once in the final defaults list", str(err))
    if twice:  # a group chosen on the command line and again by a preset that brings it (tuned=..._optuna)
        group = twice.group(1)
        given = [o for o in overrides_of(argv) if _key(o) == group]
        presets = [o for o in overrides_of(argv) if _key(o) in ("tuned", "experiment", "tune")]
        both = " and ".join([*given, *presets]) or group
        return _line(f"{both} is not accepted: {group} is chosen twice, once by a preset that brings it itself; "
                     f"give the preset alone" + (f" (without {', '.join(given)})" if given and presets else ""))
    cause = err.__cause__
    if isinstance(cause, ConfigAttributeError | ConfigKeyError) and cause.full_key:
        return _unknown_key(cause, argv, conf_dir)
    if isinstance(cause, ValidationError) and cause.full_key:
        full = str(cause.full_key)
        shown = typed(full, argv) or full
        return _line(f"{shown} is not accepted: {str(cause.msg).splitlines()[0]}")
    text = str(err) if cause is None else f"{err}: {cause}"
    return _line(text)


@contextmanager
def reported(conf_dir: Path, argv: Sequence[str] | None = None) -> Iterator[None]:
    """Run the Hydra app inside: its refusals in one line (exit 2), Hydra's other compact errors as their
    message alone (exit 1), without the ``HYDRA_FULL_ERROR`` note; ``argv`` default ``sys.argv[1:]``."""
    before = os.environ.get(FULL_ERROR)
    if before == "1":  # Hydra's full errors, as asked for
        yield
        return
    os.environ[FULL_ERROR] = "1"  # Hydra raises its errors instead of printing them
    try:
        yield
    except CompactHydraException as err:
        line = refusal(err, sys.argv[1:] if argv is None else argv, conf_dir)
        if line is not None:
            print(line, file=sys.stderr)
            sys.exit(2)
        print(str(err), file=sys.stderr)
        if isinstance(err.__cause__, OmegaConfBaseException):
            print(str(err.__cause__), file=sys.stderr)
        sys.exit(1)
    finally:
        if before is None:
            os.environ.pop(FULL_ERROR, None)
        else:
            os.environ[FULL_ERROR] = before
