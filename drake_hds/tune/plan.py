"""What a tune runs: the ``--param`` box, the generations the budget buys, and every
candidate's and held-out run.

1. ``--param KEY=LOW:HIGH`` (LOW < HIGH, finite numbers): KEY is a ``--set`` key of a real
   number, a scenario field or a ``spec.`` key of the skill spec. It is checked by applying
   ``KEY=LOW`` and ``KEY=HIGH`` to the scenario (with the ``--set`` options), so an unknown
   key or one that takes no number fails before anything runs; then the scenario with every
   parameter at LOW, and with every one at HIGH, is validated as a sweep's trial is. Its
   starting value is the scenario's (or the loaded skill spec's) current value; null where the
   key is not set.
2. CMA-ES needs at least two parameters. Its population size is Hansen's default,
   ``4 + floor(3 ln n)`` for n parameters (6 for 2, 7 for 3, 8 for 4 or 5), and the budget
   buys ``floor(budget / (population x trials_per_candidate))`` whole generations, at least
   one.
3. Common random numbers within a generation: every candidate of generation g runs the same
   draws, trials ``g N ... g N + N - 1`` of the sweep plan (N the trials per candidate), each
   drawn from (--seed, index) as ``sweep`` draws trial ``index``
   (:mod:`drake_hds.sweep.plan`). CMA-ES only ranks the candidates of a generation, so shared
   draws make that ranking depend on the parameters, not on which draws each candidate got;
   each generation gets new draws, so the search does not fit itself to N fixed draws.
4. The held-out draws are those of a sweep with seed ``--seed + HELD_OUT_STREAM``: a seed no
   candidate's draw uses (--seed is below HELD_OUT_STREAM). The starting parameters and the
   best candidate run the same K held-out draws, so their difference is the parameters'.
5. A run's overrides: the ``--set`` options, the candidate's parameters, then the drawn values
   (and the drawn ``random_seed``), so a candidate's trial is the sweep's trial with the
   parameters set.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass
from typing import Any

from pydrake.common.yaml import yaml_dump_typed

from drake_hds.errors import InputError
from drake_hds.sweep.plan import Run, SweepPlan, make_plan, yaml_number

#: The seed offset of the held-out draws (fact 4); --seed must be below it.
HELD_OUT_STREAM = 2**32
#: The ``compare`` value of a held-out run of the starting parameters.
START = "start"


def population_size(n: int) -> int:
    """CMA-ES's population for ``n`` parameters (fact 2): ``4 + floor(3 ln n)``."""
    return 4 + math.floor(3 * math.log(n))


@dataclass(frozen=True)
class Param:
    """One ``--param KEY=LOW:HIGH`` option (fact 1); ``start``: the current value, or None."""

    text: str
    key: str
    low: float
    high: float
    start: float | None = None

    @staticmethod
    def parse(text: str) -> Param:
        """Reads ``KEY=LOW:HIGH``.

        Raises:
            InputError: naming the option and what was expected.
        """
        key, sep, bounds = text.partition("=")
        key = key.strip()
        if not sep or not all(key.split(".")):
            raise InputError(f"--param {text}: expected KEY=LOW:HIGH")
        parts = bounds.split(":")
        if len(parts) != 2:
            raise InputError(f"--param {text}: expected KEY=LOW:HIGH, got {bounds.strip()!r}")
        try:
            low, high = (float(p) for p in parts)
        except ValueError:
            raise InputError(f"--param {text}: expected LOW:HIGH as two numbers, got "
                             f"{bounds.strip()!r}") from None
        if not (math.isfinite(low) and math.isfinite(high)):
            raise InputError(f"--param {text}: expected finite LOW and HIGH")
        if not low < high:
            raise InputError(f"--param {text}: expected LOW < HIGH (an empty range)")
        return Param(text=text, key=key, low=low, high=high)

    def override(self, value: float) -> str:
        """The ``--set`` text of the parameter at ``value``."""
        return f"{self.key}={yaml_number(value)}"


def _lookup(obj: Any, parts: list[str]) -> Any:
    """The value at the dotted ``parts`` of a typed object: a dataclass field, a mapping key or
    a list index."""
    for part in parts:
        if dataclasses.is_dataclass(obj):
            obj = getattr(obj, part)
        elif isinstance(obj, dict):
            obj = obj[part]
        else:
            obj = obj[int(part)]
    return obj


def current_value(scenario: Any, key: str) -> Any:
    """The value of the ``--set`` key ``key`` in ``scenario``: a scenario field, or with
    ``spec.`` the loaded skill spec's (its overrides applied)."""
    from drake_hds.scenario import SPEC_OVERRIDE_PREFIX, resolve_skill_spec
    from drake_hds.skills import load_skill_spec

    if key.startswith(SPEC_OVERRIDE_PREFIX):
        spec = load_skill_spec(resolve_skill_spec(scenario), scenario.spec_overrides)
        return _lookup(spec, key.removeprefix(SPEC_OVERRIDE_PREFIX).split("."))
    return _lookup(scenario, key.split("."))


def _check_param(base: Any, param: Param) -> Param:
    """Fact 1: the key takes LOW and HIGH; returns ``param`` with its starting value."""
    from drake_hds.scenario import override_scenario

    for bound in (param.low, param.high):
        override = param.override(bound)
        try:
            override_scenario(base, [override], key="--param")
        except InputError as e:
            detail = re.sub(r"^--param \S+: ", "", str(e))
            raise InputError(f"--param {param.text}: {param.key} does not take "
                             f"{yaml_number(bound)}: {detail}") from None
    value = current_value(base, param.key)
    if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)):
        raise InputError(f"--param {param.text}: expected a key of a real number, but "
                         f"{param.key} is {value!r}")
    return dataclasses.replace(param, start=None if value is None else float(value))


@dataclass
class TunePlan:
    """A tune's options, checked, and the runs of every candidate.

    Attributes:
        scenario: the scenario name or file as given.
        params: the --param options, with their starting values.
        trials_per_candidate: N, the draws each candidate runs.
        budget: the most tuning trials (the held-out runs come on top).
        held_out: K, the held-out draws.
        seed: the tune's seed (0 <= seed < HELD_OUT_STREAM).
        population: CMA-ES's population per generation (fact 2).
        generations: the generations the budget buys.
        sweep: the candidates' draws (fact 3): the sweep plan of --set and --vary at --seed.
        held_out_sweep: the held-out draws (fact 4).
    """

    scenario: str
    params: list[Param]
    trials_per_candidate: int
    budget: int
    held_out: int
    seed: int
    population: int
    generations: int
    sweep: SweepPlan
    held_out_sweep: SweepPlan

    @property
    def base(self) -> Any:
        """The scenario with the --set options (and the default stop_when)."""
        return self.sweep.base

    @property
    def duration(self) -> float:
        """A trial's simulated duration [s], the scale of the lift time in the score."""
        return float(self.base.duration)

    @property
    def tuning_trials(self) -> int:
        """The trials of every generation: generations x population x N."""
        return self.generations * self.population * self.trials_per_candidate

    def parameters(self) -> dict:
        """The command's parameters as tune.json stores them, the base scenario too (as
        sweep.json does), so that a rerun with others into the same --out is refused."""
        return {
            "scenario": self.scenario, "param": [p.text for p in self.params],
            "vary": [v.text for v in self.sweep.vary], "set": list(self.sweep.overrides),
            "seed": self.seed, "trials_per_candidate": self.trials_per_candidate,
            "budget": self.budget, "held_out": self.held_out,
            "base_scenario": yaml_dump_typed(self.base),
        }

    def overrides(self, values: dict[str, float]) -> list[str]:
        """The ``--set`` texts of a candidate's parameter values (by key)."""
        return [p.override(values[p.key]) for p in self.params]

    def start_values(self) -> dict[str, float | None]:
        """The starting parameters: each key's current value (None where it is not set)."""
        return {p.key: p.start for p in self.params}

    def draws(self, generation: int) -> range:
        """The sweep trial indices of ``generation``'s candidates (fact 3)."""
        n = self.trials_per_candidate
        return range(generation * n, (generation + 1) * n)

    def _runs(self, sweep: SweepPlan, values: dict[str, float] | None, indices: range,
              tag: dict, directory: str) -> list[Run]:
        from drake_hds.scenario import override_scenario

        if values is not None:
            sweep = dataclasses.replace(
                sweep, base=override_scenario(sweep.base, self.overrides(values), key="--param"))
        return [dataclasses.replace(sweep.run(index), compare_value=tag,
                                    directory=f"{directory}-{index}") for index in indices]

    def candidate_runs(self, number: int, generation: int,
                       values: dict[str, float]) -> list[Run]:
        """Candidate ``number``'s runs: its generation's draws with its parameters; in the
        records ``compare: {"candidate": number}``, in ``trials/c<number>-<index>/``."""
        return self._runs(self.sweep, values, self.draws(generation),
                          {"candidate": number}, f"c{number}")

    def held_out_runs(self, label: int | str, values: dict[str, float] | None) -> list[Run]:
        """The K held-out runs of candidate ``label`` (a number), or of the starting
        parameters (``label`` START, ``values`` None); in the records
        ``compare: {"held_out": label}``, in ``trials/held-out-<label>-<index>/``."""
        return self._runs(self.held_out_sweep, values, range(self.held_out),
                          {"held_out": label}, f"held-out-{label}")


def make_tune_plan(
    scenario: str,
    *,
    params: list[str],
    vary: list[str],
    overrides: list[str],
    seed: int,
    trials_per_candidate: int,
    budget: int,
    held_out: int,
    stop: bool = True,
) -> TunePlan:
    """Reads and checks a tune's options (facts 1-4) and loads its scenario with the --set
    options (a default ``stop_when`` unless ``stop`` is False, as ``sweep``).

    Raises:
        InputError: the first bad option, as one line.
    """
    parsed = [Param.parse(text) for text in params]
    if not 0 <= seed < HELD_OUT_STREAM:
        raise InputError(f"--seed: expected an integer from 0 to {HELD_OUT_STREAM - 1}, "
                         f"got {seed}")
    if trials_per_candidate < 1:
        raise InputError(f"--trials-per-candidate: expected a number >= 1, got "
                         f"{trials_per_candidate}")
    if held_out < 1:
        raise InputError(f"--held-out: expected a number of draws >= 1, got {held_out}")
    if len(parsed) < 2:
        raise InputError(f"--param: CMA-ES needs at least two parameters, got {len(parsed)}")
    keys = [p.key for p in parsed]
    fixed = {o.partition("=")[0].strip(): "--set" for o in overrides}
    fixed.update({v.partition("=")[0].strip(): "--vary" for v in vary})
    for k, param in enumerate(parsed):
        if param.key in keys[:k]:
            raise InputError(f"--param {param.text}: {param.key} is tuned twice")
        if param.key in fixed:
            raise InputError(f"--param {param.text}: {param.key} is also given with "
                             f"{fixed[param.key]}")
    population = population_size(len(parsed))
    generation = population * trials_per_candidate
    if budget < generation:
        raise InputError(
            f"--budget {budget}: expected at least one generation, {population} candidates "
            f"(4 + floor(3 ln {len(parsed)}) for {len(parsed)} parameters) x "
            f"{trials_per_candidate} trials = {generation} trials")
    sweep = make_plan(scenario, trials=trials_per_candidate, vary=vary, overrides=overrides,
                      seed=seed, compare=None, stop=stop)
    parsed = [_check_param(sweep.base, p) for p in parsed]
    held_out_sweep = dataclasses.replace(sweep, seed=seed + HELD_OUT_STREAM, trials=held_out)
    plan = TunePlan(
        scenario=scenario, params=parsed, trials_per_candidate=trials_per_candidate,
        budget=budget, held_out=held_out, seed=seed, population=population,
        generations=budget // generation, sweep=sweep, held_out_sweep=held_out_sweep,
    )
    # The corners of the box as whole scenarios (validated, their skill spec loaded).
    for corner in ("low", "high"):
        try:
            plan.candidate_runs(0, 0, {p.key: getattr(p, corner) for p in parsed})
        except InputError as e:
            raise InputError(f"--param: every parameter at its {corner.upper()} gives a "
                             f"scenario that is refused: {e}") from None
    return plan
