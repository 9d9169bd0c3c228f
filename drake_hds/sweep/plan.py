"""What a sweep runs: the distributions of ``--vary``, the values of ``--compare`` and every
trial's overrides, drawn from (seed, trial index) alone.

1. ``--vary KEY=uniform(a,b)`` (a < b), ``KEY=normal(m,s)`` (s > 0) or
   ``KEY=choice(v1,v2,...)`` (YAML values, split at the commas outside brackets and quotes,
   so ``choice([0,6,0],[0,-6,0])`` has two lists). KEY is a ``--set`` key: dotted, an integer
   part indexing a list (``disturbances.0.start``).
2. Trial k's value of KEY is drawn from ``numpy.random.default_rng([seed, k, h(KEY)])``, h a
   fixed hash of the key's text, so it depends on nothing else: not on the other ``--vary``
   options or their order, not on ``--trials`` or ``--compare``. Any trial can be rerun alone.
3. Unless a ``--set``, ``--vary`` or ``--compare`` gives ``random_seed``, trial k's scenario
   gets a ``random_seed`` in [0, 2**31) drawn the same way (key ``random_seed``).
4. A trial's overrides are, in order: the ``--set`` options, the drawn values (in the order of
   the ``--vary`` options), the random seed, the ``--compare`` value. A drawn number is
   written with ``repr`` and read back exactly.
5. ``--compare KEY=v1,v2,...`` (at least two YAML values, giving different scenarios) runs
   every trial once per value, with the same drawn values.
6. :meth:`SweepPlan.runs` builds and validates every run's scenario, and checks that its
   skill spec loads and its scene exists, before anything is submitted: bad input is
   reported, as one line naming the option and the trial, before a cluster is started or a
   file written.
"""

from __future__ import annotations

import hashlib
import re
import shlex
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydrake.common.yaml import yaml_dump_typed

from drake_hds._yaml import apply_overrides, parse_override
from drake_hds.errors import InputError

#: The forms of a ``--vary`` distribution, as the error messages name them.
DISTRIBUTIONS = "uniform(a,b), normal(m,s) or choice(v1,v2,...)"
#: The key of the random seed each trial gets (fact 3).
RANDOM_SEED = "random_seed"


def _key_hash(key: str) -> int:
    return int.from_bytes(hashlib.sha256(key.encode()).digest()[:8], "little")


def trial_rng(seed: int, index: int, key: str) -> np.random.Generator:
    """The random generator of trial ``index``'s value of ``key`` (fact 2)."""
    return np.random.default_rng([seed, index, _key_hash(key)])


def yaml_number(x: float) -> str:
    """``repr(x)`` as YAML reads it back as the same float: PyYAML's YAML 1.1 floats need a
    dot in the mantissa (``1e-05`` would be a string, ``1.0e-05`` is a float)."""
    text = repr(float(x))
    mantissa, e, exponent = text.partition("e")
    return f"{mantissa}.0e{exponent}" if e and "." not in mantissa else text


def split_items(text: str) -> list[str]:
    """``text`` split at the commas outside brackets, braces and quotes, each item stripped."""
    items, depth, quote, start = [], 0, None, 0
    for i, ch in enumerate(text):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth == 0:
            items.append(text[start:i].strip())
            start = i + 1
    items.append(text[start:].strip())
    return items


def _parse_values(option: str, text: str, key: str, items_text: str) -> tuple[tuple, tuple]:
    """The items of a choice or a --compare list: (their texts, their YAML values)."""
    items = split_items(items_text)
    if any(not item for item in items):
        raise InputError(f"{option} {text}: expected values separated by commas, "
                         f"got an empty one")
    values = tuple(parse_override(f"{key}={item}", key=option)[1] for item in items)
    return tuple(items), values


@dataclass(frozen=True)
class Vary:
    """One ``--vary KEY=DISTRIBUTION`` option (fact 1).

    Attributes:
        text: the option as given.
        key: the dotted key.
        kind: ``"uniform"``, ``"normal"`` or ``"choice"``.
        numbers: (a, b) of a uniform, (m, s) of a normal; () for a choice.
        items: the texts of a choice's values; () otherwise.
        values: a choice's values as YAML reads them; () otherwise.
    """

    text: str
    key: str
    kind: str
    numbers: tuple[float, ...] = ()
    items: tuple[str, ...] = ()
    values: tuple = ()

    @staticmethod
    def parse(text: str) -> Vary:
        """Reads ``KEY=uniform(a,b)``, ``KEY=normal(m,s)`` or ``KEY=choice(v1,...)``.

        Raises:
            InputError: naming the option and what was expected.
        """
        key, sep, dist = text.partition("=")
        key = key.strip()
        if not sep or not all(key.split(".")):
            raise InputError(f"--vary {text}: expected KEY={DISTRIBUTIONS}")
        match = re.fullmatch(r"\s*(\w+)\s*\((.*)\)\s*", dist, flags=re.DOTALL)
        if match is None:
            raise InputError(f"--vary {text}: expected KEY={DISTRIBUTIONS}")
        kind, args = match.groups()
        if kind == "choice":
            items, values = _parse_values("--vary", text, key, args)
            return Vary(text=text, key=key, kind=kind, items=items, values=values)
        if kind not in ("uniform", "normal"):
            raise InputError(f"--vary {text}: unknown distribution {kind!r} "
                             f"(expected {DISTRIBUTIONS})")
        names = "a, b" if kind == "uniform" else "m, s"
        parts = split_items(args)
        try:
            numbers = tuple(float(p) for p in parts)
        except ValueError:
            numbers = ()
        if len(parts) != 2 or len(numbers) != 2 or not all(np.isfinite(numbers)):
            raise InputError(f"--vary {text}: expected {kind}({names}) with 2 finite numbers, "
                             f"got {args.strip()!r}")
        if kind == "uniform" and not numbers[0] < numbers[1]:
            raise InputError(f"--vary {text}: expected uniform(a,b) with a < b")
        if kind == "normal" and not numbers[1] > 0:
            raise InputError(f"--vary {text}: expected normal(m,s) with s > 0")
        return Vary(text=text, key=key, kind=kind, numbers=numbers)

    def draw(self, seed: int, index: int) -> tuple[Any, str]:
        """Trial ``index``'s value (for the records) and its text (for ``--set``)."""
        rng = trial_rng(seed, index, self.key)
        if self.kind == "choice":
            k = int(rng.integers(len(self.items)))
            return self.values[k], self.items[k]
        a, b = self.numbers
        x = float(rng.uniform(a, b) if self.kind == "uniform" else rng.normal(a, b))
        return x, yaml_number(x)


@dataclass(frozen=True)
class Compare:
    """The ``--compare KEY=v1,v2,...`` option (fact 5): its key, the values' texts (the
    report's column labels are ``KEY=text``) and the values as YAML reads them."""

    text: str
    key: str
    items: tuple[str, ...]
    values: tuple

    @staticmethod
    def parse(text: str) -> Compare:
        key, sep, rest = text.partition("=")
        key = key.strip()
        if not sep or not all(key.split(".")):
            raise InputError(f"--compare {text}: expected KEY=v1,v2,...")
        items, values = _parse_values("--compare", text, key, rest)
        if len(items) < 2:
            raise InputError(f"--compare {text}: expected at least two values")
        return Compare(text=text, key=key, items=items, values=values)


@dataclass(frozen=True)
class Run:
    """One simulation of a sweep: trial ``index`` (with the ``compare``-th value of
    ``--compare``, or None).

    Attributes:
        parameters: the drawn values by key, and ``random_seed`` when drawn (fact 3).
        overrides: the run's own ``--set`` options after the sweep's ``--set`` (fact 4).
        scenario_yaml: the validated scenario, as ``yaml_dump_typed`` writes it (what the
            worker loads).
        compare_value: the ``--compare`` value, or None; whatever else tells runs of one
            index apart in the records (``drake-hds tune``'s candidate).
        directory: the run's directory under ``trials/``, when not :attr:`name`'s default.
    """

    index: int
    compare: int | None
    parameters: dict[str, Any]
    overrides: tuple[str, ...]
    scenario_yaml: str
    compare_value: Any = None
    directory: str | None = None

    @property
    def name(self) -> str:
        """The run's directory under ``trials/``: ``<index>``, with --compare
        ``<index>-<position of the value>``, unless :attr:`directory` gives another."""
        if self.directory is not None:
            return self.directory
        return str(self.index) if self.compare is None else f"{self.index}-{self.compare}"


@dataclass
class SweepPlan:
    """A sweep's parameters, the scenario they start from and what each trial runs.

    Attributes:
        scenario: the scenario name or file as given.
        trials: the number of trials (each run once per --compare value).
        vary: the --vary options.
        overrides: the --set options.
        seed: the sweep's seed (>= 0).
        compare: the --compare option, or None.
        base: the scenario with the --set options applied.
        draws_seed: whether each trial gets a drawn ``random_seed`` (fact 3).
        stop_overrides: the ``--set stop_when=...`` the sweep added to ``base`` (none when the
            scenario has its own ``stop_when`` or with ``--no-stop``).
        checked: the (skill spec, scene) pairs already found to load (each is checked once,
            not per trial).
    """

    scenario: str
    trials: int
    vary: list[Vary]
    overrides: list[str]
    seed: int
    compare: Compare | None
    base: Any
    draws_seed: bool
    stop_overrides: list[str] = field(default_factory=list)
    checked: set[tuple[str, str]] = field(default_factory=set, repr=False)

    def parameters(self) -> dict:
        """The command's parameters as sweep.json stores them; the base scenario's YAML too,
        so that a rerun after the scenario file (or a default) changed is refused."""
        return {
            "scenario": self.scenario, "trials": self.trials,
            "vary": [v.text for v in self.vary], "set": list(self.overrides),
            "seed": self.seed, "compare": self.compare.text if self.compare else None,
            "base_scenario": yaml_dump_typed(self.base),
        }

    def compare_labels(self) -> list[str]:
        """The report's column labels: ``KEY=value`` per --compare value, or ``["all"]``."""
        if self.compare is None:
            return ["all"]
        return [f"{self.compare.key}={item}" for item in self.compare.items]

    def _positions(self) -> list[int | None]:
        return [None] if self.compare is None else list(range(len(self.compare.values)))

    def trial_runs(self, index: int, positions: list[int | None]) -> list[Run]:
        """Trial ``index``'s runs with the --compare values at ``positions`` ([None] without
        --compare), their scenarios validated. The drawn values are applied once, then each
        compared value.

        Raises:
            InputError: a drawn or compared value that the scenario does not accept, naming
                the option, the trial and the value.
        """
        from drake_hds.robot import resolve_scene
        from drake_hds.scenario import load_scenario_spec

        drawn = self.base
        parameters: dict[str, Any] = {}
        chosen: list[str] = []  # the drawn values, as the errors name them
        for vary in self.vary:
            value, text = vary.draw(self.seed, index)
            parameters[vary.key] = value
            chosen.append(f"{vary.key}={text}")
            drawn = _apply(drawn, chosen[-1], f"--vary {vary.text}", index)
        seed_override = []
        if self.draws_seed:
            seed = int(trial_rng(self.seed, index, RANDOM_SEED).integers(2**31))
            parameters[RANDOM_SEED] = seed
            seed_override.append(f"{RANDOM_SEED}={seed}")
            drawn = _apply(drawn, seed_override[0], RANDOM_SEED, index)
        runs = []
        for j in positions:
            scenario, compared, compare_value = drawn, [], None
            if j is not None:
                compare_value = self.compare.values[j]
                compared.append(f"{self.compare.key}={self.compare.items[j]}")
                scenario = _apply(scenario, compared[0], f"--compare {self.compare.text}", index)
            where = f"{self.scenario} trial {index} ({', '.join(chosen + compared)})"
            scenario.validate(where=where)
            # What validate leaves to the build: the skill spec loads, the scene exists.
            files = (scenario.skill_spec, tuple(scenario.spec_fragments),
                     tuple(scenario.spec_overrides), scenario.scene)
            if files not in self.checked:
                try:
                    load_scenario_spec(scenario)
                    resolve_scene(scenario.scene)
                except InputError as e:
                    raise InputError(f"{where}: {e}") from None
                self.checked.add(files)
            runs.append(Run(index=index, compare=j, parameters=parameters,
                            overrides=(*chosen, *seed_override, *compared),
                            scenario_yaml=yaml_dump_typed(scenario),
                            compare_value=compare_value))
        return runs

    def run(self, index: int, compare: int | None = None) -> Run:
        """Run ``index`` with the ``compare``-th --compare value (see :meth:`trial_runs`)."""
        return self.trial_runs(index, [compare])[0]

    def runs(self) -> list[Run]:
        """Every run, trial by trial (each trial's --compare values together), validated.

        Raises:
            InputError: a drawn value the scenario does not accept; two --compare values
                that give the same scenario (``1,1.0`` for a number).
        """
        positions = self._positions()
        runs = [run for index in range(self.trials) for run in self.trial_runs(index, positions)]
        if self.compare is not None:
            seen: dict[str, str] = {}
            first_trial = runs[:len(self.compare.items)]
            for run, item in zip(first_trial, self.compare.items, strict=True):
                if run.scenario_yaml in seen:
                    raise InputError(f"--compare {self.compare.text}: {seen[run.scenario_yaml]} "
                                     f"and {item} give the same scenario")
                seen[run.scenario_yaml] = item
        return runs

    def simulate_commands(self, index: int) -> list[str]:
        """The ``drake-hds simulate`` command of trial ``index`` (one per --compare value):
        the scenario and every override of the run, as a shell line."""
        commands = []
        for run in self.trial_runs(index, self._positions()):
            words = ["drake-hds", "simulate", self.scenario]
            for override in [*self.overrides, *self.stop_overrides, *run.overrides]:
                words += ["--set", override]
            commands.append(shlex.join(words))
        return commands


def _apply(scenario, override: str, option: str, index: int):
    """``override_scenario(scenario, [override])``, its error naming the option and the
    trial."""
    from drake_hds.scenario import override_scenario

    try:
        return override_scenario(scenario, [override], key="--set")
    except InputError as e:
        detail = str(e).removeprefix(f"--set {override}: ")
        raise InputError(f"{option}: trial {index} ({override}): {detail}") from None


def make_plan(
    scenario: str,
    *,
    trials: int,
    vary: list[str],
    overrides: list[str],
    seed: int,
    compare: str | None,
    stop: bool = True,
) -> SweepPlan:
    """Reads and checks a sweep's options and loads its scenario with the ``--set`` options
    (each trial's own values are checked by :meth:`SweepPlan.runs`). With ``stop``, a
    scenario without ``stop_when`` gets the default :class:`~drake_hds.scenario.StopWhen`:
    each trial ends once its outcome is decided.

    Raises:
        InputError: the first bad option, as one line.
    """
    from drake_hds.scenario import StopWhen, load_scenario

    if trials < 1:
        raise InputError(f"--trials: expected a number of trials >= 1, got {trials}")
    if seed < 0:
        raise InputError(f"--seed: expected an integer >= 0, got {seed}")
    varied = [Vary.parse(text) for text in vary]
    compared = Compare.parse(compare) if compare is not None else None
    keys = [v.key for v in varied] + ([compared.key] if compared else [])
    set_keys = {o.partition("=")[0].strip() for o in overrides}
    for k, key in enumerate(keys):
        option = f"--vary {varied[k].text}" if k < len(varied) else f"--compare {compare}"
        if key in keys[:k]:
            raise InputError(f"{option}: {key} is varied or compared twice")
        if key in set_keys:
            raise InputError(f"{option}: {key} is also given with --set")
    base = load_scenario(scenario, overrides)
    stop_overrides: list[str] = []
    if stop and base.stop_when is None:
        default = StopWhen()
        stop_overrides = [f"stop_when={{lifted_for: {default.lifted_for!r}, "
                          f"off_table: {str(default.off_table).lower()}}}"]
        base = apply_overrides(base, stop_overrides, key="--set")
    return SweepPlan(
        scenario=scenario, trials=trials, vary=varied, overrides=list(overrides), seed=seed,
        compare=compared, base=base, draws_seed=RANDOM_SEED not in set_keys | set(keys),
        stop_overrides=stop_overrides,
    )
