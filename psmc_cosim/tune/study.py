"""The Optuna study of a tune in a journal file beside the trials' Parquet file
(``TRIALS.parquet.study``, Optuna's JournalFileBackend: one JSON line per change, appended and
flushed at once, so a tune killed outright keeps every finished trial).

The study's user attrs hold the spec's digest: --resume refuses the study of another spec.
A trial left RUNNING by a kill is told FAIL on resume (its row says so) and its parameters are
enqueued, so the resumed tune runs them again.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import ParameterError

if TYPE_CHECKING:
    import optuna

    from .spec import Tune

STUDY_NAME = "psmc-tune"
DIGEST_ATTR = "psmc_spec_digest"
KILLED = "killed while running; its parameters (if drawn) run again as a later trial"
ATTR = "psmc"   # the user attr of a trial's numbers: metrics, reason, constraints, feasible, ...


def study_path(out: str | os.PathLike) -> Path:
    """The study's journal file beside the trials' Parquet file ``out``: ``<name>.study``.

    Args:
        out: The trials' Parquet file.

    Returns:
        The journal's path.
    """
    out = Path(out)
    return out.with_name(out.name + ".study")


def make_sampler(tune: Tune, offset: int = 0) -> optuna.samplers.BaseSampler:
    """TPE (multivariate, constant liar for trials in flight), CMA-ES or NSGA-II, seeded from the
    spec (``offset``: the trials already in the study, so that a resumed tune draws anew). TPE and
    NSGA-II read each trial's constraint values (Trial.set_constraint, Optuna 5); CMA-ES has no
    constraint handling and is told a penalised value (objective.penalised).

    Args:
        tune: The loaded spec (its sampler, seed and trials).
        offset: Added to the seed.

    Returns:
        The Optuna sampler.
    """
    import warnings

    import optuna

    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)

    seed = tune.seed + offset
    if tune.sampler == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    if tune.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed, population_size=max(4, min(50, tune.trials // 5)))
    return optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=True)


def _storage(path):
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    return JournalStorage(JournalFileBackend(str(path)))


def _repair(path):
    """Cut a last line that a kill left unfinished (Optuna skips it, but a line appended after it
    would be unreadable), and remove the journal's lock file a kill may have left behind
    (one tune works on a study at a time)."""
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with open(path, "r+b") as f:
            f.truncate(data.rfind(b"\n") + 1)
    lock = Path(str(path) + ".lock")
    if lock.is_symlink() or lock.exists():
        os.remove(lock)


def open_study(tune: Tune, out: str | os.PathLike, resume: bool) -> tuple[optuna.Study, int]:
    """The study of ``tune`` beside ``out``: a new one, or with ``resume`` the one there, its trials a kill
    left RUNNING recovered (`recover`).

    Args:
        tune: The loaded spec (`spec.Tune`).
        out: The trials' Parquet file; the study is `study_path(out)`.
        resume: Continue the study there (True) or make a new one (False).

    Returns:
        (optuna.Study, the number of trials it already holds).

    Raises:
        ParameterError: a study is there without ``resume``, or with ``resume`` it is not one of this spec.
    """
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    path = study_path(out)
    if path.exists() and not resume:
        raise ParameterError(f"--out: {path} already holds a tune's study; give --resume to continue it or a new --out")
    if path.exists():
        _repair(path)
        storage = _storage(path)
        try:
            study = optuna.load_study(study_name=STUDY_NAME, storage=storage)
        except KeyError:
            raise ParameterError(f"--resume: {path} holds no psmc tune study; give a new --out") from None
        if study.user_attrs.get(DIGEST_ATTR) != tune.digest:
            raise ParameterError(f"--resume: {path} is the study of another spec (its loop, search, goals or sampler "
                                 "differ); give a new --out or drop --resume")
        held = len(study.trials)
        study = optuna.load_study(study_name=STUDY_NAME, storage=storage, sampler=make_sampler(tune, held))
        recover(study, storage, tune.keys)
        return study, held
    directions = [g.sense for g in tune.objectives]
    path.parent.mkdir(parents=True, exist_ok=True)
    study = optuna.create_study(storage=_storage(path), study_name=STUDY_NAME, directions=directions,
                                sampler=make_sampler(tune))
    study.set_user_attr(DIGEST_ATTR, tune.digest)
    study.set_user_attr("spec", str(tune.path))
    return study, 0


def recover(study, storage, keys):
    """Tell FAIL every trial a kill left RUNNING in ``study`` (held by ``storage``) and enqueue its
    parameters (unless the kill came before all of ``keys`` were drawn); returns their numbers.
    The trial's user attr is set through the storage's public interface (a FrozenTrial has none)."""
    from optuna.trial import TrialState

    killed = [t for t in study.get_trials(deepcopy=False) if t.state == TrialState.RUNNING]
    study_id = storage.get_study_id_from_name(study.study_name) if killed else None
    for t in killed:
        storage.set_trial_user_attr(storage.get_trial_id_from_study_id_trial_number(study_id, t.number),
                                    ATTR, {"reason": KILLED})
        study.tell(t.number, state=TrialState.FAIL)
        if set(keys) <= set(t.params):
            study.enqueue_trial(t.params, user_attrs={"reasked_from": t.number})
    return [t.number for t in killed]


def finished(study: optuna.Study) -> list[optuna.trial.FrozenTrial]:
    """The trials that count toward --trials: every finished trial except those a kill left RUNNING.

    Args:
        study: The study.

    Returns:
        Those trials.
    """
    return [t for t in study.get_trials(deepcopy=False)
            if t.state.is_finished() and t.user_attrs.get(ATTR, {}).get("reason") != KILLED]
