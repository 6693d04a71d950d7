"""Every setting of a run, once: one frozen dataclass per experiment-file section.

=====================  ===========================  ===========================================
YAML section           class                        what it holds
=====================  ===========================  ===========================================
``environment:``       :class:`EnvSettings`         the VMAS env (``env_config``)
``policy:``            :class:`PolicySettings`      the policy network and its comm radius
``intrinsic:``         :class:`IntrinsicSettings`   CoHet's intrinsic reward (cohet_* only)
``runner:``            :class:`RunnerSettings`      sampling and resources
``fault_tolerance:``   :class:`FaultToleranceSettings`  restarting crashed EnvRunners, lost trials
``evaluation:``        :class:`EvaluationSettings`  held-out evaluation, the absolute metric
``config:``            :class:`PPOSettings`         PPO's own keys, RLlib's names
``diversity:``         :class:`DiversitySettings`   SND logged during training
=====================  ===========================  ===========================================

HetGPPO's network options, ``policy.model_config`` of the hetgppo and ippo policies, are
:class:`HetGPPOSettings` (a section nested in ``policy:``).

Each field holds its default, what it accepts (a :class:`Spec`, which gives the error
message) and where the default comes from ("paper", "reference code": the authors' public
code, "our choice", "RLlib default"); see ``docs/design.md``. A field without a ``Spec`` is
filled in by :class:`RunSettings` (e.g. the scenario, CoHet's variant), not read from YAML.
:meth:`Section.from_mapping` checks one YAML mapping against its class (unknown key: the
closest valid one; wrong value: what it accepts), so validation and defaults are the same
table. The learner and connectors read their settings back from the built config with
:meth:`IntrinsicSettings.from_learner_config`.

Pure Python (no Ray, no torch): experiment files are checked before Ray is imported.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

S = TypeVar("S", bound="Section")


class ExperimentError(ValueError):
    """A user error in an experiment file, a ``--set`` override or a settings argument.

    The message is the whole report: it names the key (``config.lr``, ``intrinsic.beta``),
    says what is wrong and what to do, and fits on one line. The CLI prints it and exits 2.
    """


# ---------------------------------------------------------------- what a value accepts


@dataclass(frozen=True)
class Spec:
    """What one key accepts.

    Attributes:
        kind: The accepted values in words, for error messages ("a number > 0").
        accepts: Whether a (parsed YAML) value is acceptable.
    """

    kind: str
    accepts: Callable[[Any], bool]


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and not math.isnan(v)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def number(lo: float | None = None, *, open_lo: bool = False, hi: float | None = None) -> Spec:
    """A number (int or float), optionally bounded: ``[lo, hi]`` or ``(lo, hi]``."""
    words = "a number"
    if lo is not None:
        words += f" {'>' if open_lo else '>='} {lo:g}"
    if hi is not None:
        words += f"{' and' if lo is not None else ''} <= {hi:g}"

    def accepts(v: Any) -> bool:
        if not _is_number(v):
            return False
        if lo is not None and (v <= lo if open_lo else v < lo):
            return False
        return hi is None or v <= hi

    return Spec(words, accepts)


def integer(lo: int) -> Spec:
    """An int ``>= lo``."""
    return Spec(f"an integer >= {lo}", lambda v: _is_int(v) and v >= lo)


def optional(spec: Spec) -> Spec:
    """``spec`` or null."""
    return Spec(f"{spec.kind} or null", lambda v: v is None or spec.accepts(v))


def choice(*values: str) -> Spec:
    """One of ``values``."""
    return Spec(f"one of {list(values)}", lambda v: v in values)


def _is_schedule(v: Any) -> bool:
    return (
        isinstance(v, list)
        and len(v) > 0
        and all(
            isinstance(p, list) and len(p) == 2 and _is_int(p[0]) and _is_number(p[1])
            for p in v
        )
    )


def number_or_schedule(base: Spec) -> Spec:
    """``base``, or an RLlib schedule ``[[timestep, value], ...]`` (starting at timestep 0)."""
    return Spec(
        f"{base.kind} or a schedule [[timestep, value], ...]",
        lambda v: base.accepts(v) or (_is_schedule(v) and v[0][0] == 0),
    )


def _module_found(path: str) -> bool:
    """Whether the module of ``module.ClassName`` can be found (found, not imported: an
    experiment file is checked before Ray is imported). The current folder is importable
    (:func:`~rllib_cohet.user_folder.put_user_folder_on_path`), as where it is imported."""
    import importlib.util

    from rllib_cohet.user_folder import put_user_folder_on_path

    put_user_folder_on_path()
    try:
        return importlib.util.find_spec(path.rpartition(".")[0]) is not None
    except (ImportError, ValueError):
        return False


BOOL = Spec("true or false", lambda v: isinstance(v, bool))
TEXT = Spec("a string", lambda v: isinstance(v, str) and v != "")
MAPPING = Spec("a mapping", lambda v: isinstance(v, dict))
PROBABILITY = number(0, hi=1)


def check_keys(
    block: Mapping[str, Any],
    specs: Mapping[str, Spec],
    prefix: str,
    legacy: Mapping[str, str] | None = None,
    managed: Mapping[str, str] | None = None,
    *,
    also_valid: tuple[str, ...] = (),
    legacy_what: str = "an old-API-stack key that RLlib's new stack ignores",
) -> None:
    """Checks every key of ``block`` against ``specs`` (names in messages: ``prefix + key``).

    Args:
        block: The mapping to check.
        specs: Its valid keys and what each accepts.
        prefix: The block's name in messages (``"config."``; ``""`` for the experiment).
        legacy: Old keys -> their replacement ("... is {legacy_what}; use ...").
        managed: Keys set elsewhere here -> why ("... is not set here: ...").
        also_valid: Further names to suggest for a typo (aliases, ``base``).
        legacy_what: How ``legacy`` keys are described.

    Raises:
        ExperimentError: The first bad key or value, with the fix.
    """
    for key, value in block.items():
        if not isinstance(key, str):
            raise ExperimentError(f"{prefix}{key!r}: keys must be strings")
        if key not in specs:
            if legacy and key in legacy:
                raise ExperimentError(f"{prefix}{key} is {legacy_what}; use {legacy[key]}")
            if managed and key in managed:
                raise ExperimentError(f"{prefix}{key} is not set here: {managed[key]}")
            valid = [*specs, *also_valid]
            match = difflib.get_close_matches(key, valid, n=1, cutoff=0.6)
            hint = f"did you mean {prefix}{match[0]}?" if match else f"valid keys: {sorted(valid)}"
            where = f"in {prefix.rstrip('.')}" if prefix else "in the experiment"
            raise ExperimentError(f"unknown key {prefix}{key} {where}; {hint}")
        spec = specs[key]
        if not spec.accepts(value):
            raise ExperimentError(
                f"{prefix}{key} must be {spec.kind}, got {value!r} ({type(value).__name__})"
            )


# ---------------------------------------------------------------- sections


def setting(default: Any, accepts: Spec, source: str, *, factory: bool = False) -> Any:
    """A settable field: its default, what it accepts, where the default comes from.

    Args:
        default: The default value (with ``factory``: a zero-argument callable making it).
        accepts: The values a file or a caller may give.
        source: Where the default comes from, in a few words.
        factory: ``default`` is a factory (mutable defaults such as ``dict``).
    """
    metadata = {"accepts": accepts, "source": source}
    if factory:
        return field(default_factory=default, metadata=metadata)
    return field(default=default, metadata=metadata)


class Section:
    """Base of every settings dataclass: the YAML section name and the key check."""

    #: The section's name in an experiment file.
    SECTION: ClassVar[str] = ""

    @classmethod
    def specs(cls) -> dict[str, Spec]:
        """The keys a file may set in this section -> what each accepts."""
        return {f.name: f.metadata["accepts"] for f in dataclasses.fields(cls)
                if "accepts" in f.metadata}

    @classmethod
    def defaults(cls) -> dict[str, Any]:
        """Every settable key -> its default."""
        out = {}
        for f in dataclasses.fields(cls):
            if "accepts" in f.metadata:
                out[f.name] = (f.default if f.default is not dataclasses.MISSING
                               else f.default_factory())
        return out

    @classmethod
    def from_mapping(cls: type[S], data: Mapping[str, Any] | None, **derived: Any) -> S:
        """The section from one YAML mapping (checked), plus the fields set by the builder.

        Raises:
            ExperimentError: An unknown key (with the closest valid one) or a bad value.
        """
        data = dict(data or {})
        check_keys(data, cls.specs(), f"{cls.SECTION}.")
        return cls(**data, **derived)

    def _require(self, ok: bool, key: str, what: str) -> None:
        if not ok:
            raise ExperimentError(
                f"{self.SECTION}.{key} must be {what}, got {getattr(self, key)!r}"
            )


#: ``environment.vmas_semantics``: the installed VMAS 1.5's scenarios, or VMAS 1.2.x's numbers
#: (the VMAS the CoHet authors ran) for :data:`VMAS_1_2_SCENARIOS`.
VMAS_SEMANTICS: tuple[str, ...] = ("1.5", "1.2")
#: The scenarios ``vmas_semantics: "1.2"`` changes (``rllib_cohet/envs/vmas_semantics.py``).
VMAS_1_2_SCENARIOS: tuple[str, ...] = ("joint_passage", "reverse_transport", "mpe/simple_spread")


@dataclass(frozen=True)
class EnvSettings(Section):
    """The VMAS env: the ``env_config`` of our RLlib env (``VmasConfig`` is this class).

    ``scenario`` comes from the experiment's ``env:``; ``seed`` (the first reset's) defaults
    to RLlib's ``config.debugging(seed=...)``, offset per EnvRunner.
    """

    SECTION: ClassVar[str] = "environment"

    scenario_kwargs: dict[str, Any] = setting(
        dict, MAPPING, "VMAS's own defaults; the scenario's make_world reads them", factory=True)
    heterogeneity: Any = setting(
        None,
        Spec("'preset', 'none', a mapping {trait: value(s)} or null",
             lambda v: v is None or v in ("preset", "none") or isinstance(v, dict)),
        "our choice: null = the paper's preset where the scenario has one "
        "(envs/heterogeneity.py), else none")
    max_steps: int = setting(200, integer(1), "paper: episodes of 200 steps")
    device: str = setting("cpu", TEXT, "our choice: VMAS on the CPU (torch device name)")
    vmas_semantics: str = setting(
        "1.5", Spec(f"one of {list(VMAS_SEMANTICS)}, a quoted string (\"1.2\", not 1.2)",
                    lambda v: v in VMAS_SEMANTICS),
        "our choice: the installed VMAS 1.5's scenarios ('1.2': VMAS 1.2.x's rewards and "
        "physics, the reference code's VMAS, for joint_passage, reverse_transport and "
        "mpe/simple_spread only)")
    scenario: str = "navigation"
    seed: int | None = None
    #: The keys a file or caller gave (``env_config`` holds those, as given).
    given_keys: tuple[str, ...] = field(default=(), compare=False, repr=False)

    def __post_init__(self) -> None:
        self._require(self.specs()["vmas_semantics"].accepts(self.vmas_semantics),
                      "vmas_semantics", self.specs()["vmas_semantics"].kind)
        if self.vmas_semantics == "1.2" and self.scenario not in VMAS_1_2_SCENARIOS:
            raise ExperimentError(
                f"environment.vmas_semantics '1.2' is defined for {list(VMAS_1_2_SCENARIOS)} "
                f"only, not {self.scenario!r}; use '1.5' (the default) or remove it")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | None, **derived: Any) -> EnvSettings:
        return super().from_mapping(data, given_keys=tuple(data or ()), **derived)

    @classmethod
    def from_env_config(cls, env_config: Mapping[str, Any]) -> EnvSettings:
        """The settings from an RLlib ``env_config`` dict (every field may be given)."""
        valid = [f.name for f in dataclasses.fields(cls) if f.name != "given_keys"]
        unknown = sorted(set(env_config) - set(valid))
        if unknown:
            raise ExperimentError(
                f"Unknown env_config keys {unknown}; valid keys: {sorted(valid)}.")
        settings = cls(**env_config)
        settings._require(integer(1).accepts(settings.max_steps), "max_steps",
                          "a positive int")
        return settings

    def env_config(self) -> dict[str, Any]:
        """The ``env_config`` dict: the scenario and the keys that were given."""
        return {"scenario": self.scenario, **{k: getattr(self, k) for k in self.given_keys}}


#: Communication radius of the GNN (and of CoHet's neighbourhoods) per scenario. Our choice:
#: the paper gives none. VMAS worlds span about [-1, 1]^2; joint_passage's two agents are
#: linked by a 0.5 rod, so a radius above that keeps them always in contact.
DEFAULT_COMM_RADIUS: dict[str, float] = {"joint_passage": 0.6}
#: The radius of every scenario not in :data:`DEFAULT_COMM_RADIUS` (our choice).
COMM_RADIUS = 0.45


#: ``policy.sharing``: each agent its own parameters, or one network for all agents.
SHARING: tuple[str, ...] = ("none", "all")
GROUPS = Spec(
    "a mapping {group name: [agent ids]}",
    lambda v: isinstance(v, dict) and all(
        isinstance(k, str) and isinstance(m, list) and m and all(
            isinstance(a, str) and a for a in m) for k, m in v.items()))


@dataclass(frozen=True)
class PolicySettings(Section):
    """The policy network every agent runs (one module per agent; by default its own
    parameters, or, with ``sharing``/``groups``, its group's: see
    :class:`~rllib_cohet.rl_modules.HetGPPOMultiRLModule`).

    ``model_config`` keys belong to the chosen module: HetGPPO's network (policies
    :data:`HETGPPO_POLICIES`) takes :class:`HetGPPOSettings`, checked here with the rest;
    ``ippo_mlp`` takes RLlib's ``DefaultModelConfig`` keys, checked where the config is built
    (they need RLlib).
    """

    SECTION: ClassVar[str] = "policy"

    name: str | None = setting(
        None, optional(TEXT),
        "our choice: 'hetgppo' under a CoHet variant, else the variant itself")
    comm_radius: float | None = setting(
        None, optional(number(0, open_lo=True)),
        "our choice: DEFAULT_COMM_RADIUS per scenario (the paper gives none); "
        "also CoHet's neighbourhood radius")
    model_config: dict[str, Any] = setting(
        dict, MAPPING, "the module's own defaults", factory=True)
    sharing: str = setting(
        "none", choice(*SHARING),
        "our choice: 'none' (HetGPPO: each agent its own parameters); 'all': one network "
        "for every agent (HomGPPO, the HetGPPO paper's baseline)")
    groups: dict[str, list[str]] = setting(
        dict, GROUPS,
        "our choice: none; {group: [agent ids]} shares parameters within each group "
        "(sharing by type), the other agents keep their own", factory=True)

    def __post_init__(self) -> None:
        if self.groups and self.sharing != "none":
            raise ExperimentError(
                f"policy.groups is sharing by group; with policy.sharing {self.sharing!r} "
                f"remove one of them (valid: sharing {list(SHARING)}, or groups)")
        seen: dict[str, str] = {}
        for name, members in self.groups.items():
            for aid in members:
                if aid in seen:
                    raise ExperimentError(
                        f"policy.groups: agent {aid!r} is in two groups ({seen[aid]!r} and "
                        f"{name!r}); put every agent in at most one group")
                seen[aid] = name

    def share_groups(self, agents: list[str]) -> list[list[str]]:
        """The agents that share parameters, groups of 2 or more in ``agents`` order.

        Raises:
            ExperimentError: A group names an agent ``agents`` does not have.
        """
        if self.sharing == "all":
            return [list(agents)] if len(agents) > 1 else []
        out = []
        for name, members in self.groups.items():
            unknown = [aid for aid in members if aid not in agents]
            if unknown:
                raise ExperimentError(
                    f"policy.groups.{name} names {unknown}, not agents of this scenario; "
                    f"valid agent ids: {list(agents)}")
            group = [aid for aid in agents if aid in members]
            if len(group) > 1:
                out.append(group)
        return out

    def radius(self, scenario: str) -> float:
        """The communication radius for ``scenario`` (the given one, else our default)."""
        if self.comm_radius is not None:
            return float(self.comm_radius)
        return DEFAULT_COMM_RADIUS.get(scenario, COMM_RADIUS)


#: The policies whose agents run HetGPPO's network (``policy.model_config``:
#: :class:`HetGPPOSettings`); ``rllib_cohet.config.POLICIES`` builds them as joint modules.
HETGPPO_POLICIES: tuple[str, ...] = ("hetgppo", "ippo")
#: The activations of the network's MLPs (``rllib_cohet.nn.ACTIVATIONS`` builds them).
ACTIVATIONS: tuple[str, ...] = ("tanh", "relu", "elu", "gelu", "silu", "leaky_relu", "identity")
#: Where the value decoder Gamma_i reads h_i from.
CRITICS: tuple[str, ...] = ("shared", "separate")


@dataclass(frozen=True)
class HetGPPOSettings(Section):
    """HetGPPO's network options, ``policy.model_config`` of the hetgppo and ippo policies.

    Agent i's networks (Sec. 3.2, Eq. 1): the encoder omega_i (``z_i = omega_i(x_i)``), the
    message MLPs psi_i and phi_i (``h_i = psi_i(z_i) + sum_{j in N_i} phi_i(z_j || e_ij)``),
    the policy decoder Omega_i and the value decoder Gamma_i. The paper gives no sizes.
    ``critic``, ``node_velocity`` and ``edge_distance`` are the CoHet authors' network options
    (docs/reference_profile.md); their defaults keep the paper's text and HetGPPO's default.
    The built config's ``model_config`` holds the keys given (as given); the module reads
    them back with :meth:`from_model_config`.
    """

    SECTION: ClassVar[str] = "policy.model_config"

    hidden: tuple[int, ...] = setting(
        (128,), Spec("a list of integers >= 1 (hidden widths)",
                     lambda v: isinstance(v, list | tuple) and all(_is_int(w) and w >= 1
                                                                   for w in v)),
        "our choice: one hidden layer of 128 per MLP (omega, psi, phi, Omega, Gamma) keeps a "
        "45-epoch iteration within budget on 2 cores; the reference code: 2x128 message MLPs")
    z_dim: int = setting(64, integer(1), "our choice: the size of z_i, the message an agent "
                         "broadcasts (the paper gives none)")
    h_dim: int = setting(64, integer(1), "our choice: the size of h_i, the GNN output both "
                         "decoders read (the paper gives none)")
    activation: str = setting("tanh", choice(*ACTIVATIONS), "our choice (HetGPPO's: tanh)")
    critic: str = setting(
        "shared", choice(*CRITICS),
        "HetGPPO's default: Gamma_i reads the policy's h_i ('separate': the value has its own "
        "omega, psi, phi before Gamma_i, the CoHet authors' late scripts)")
    node_velocity: bool = setting(
        False, BOOL, "paper's text: x_i drops the agent's own velocity (true keeps it, the "
        "CoHet authors' code)")
    edge_distance: bool = setting(
        False, BOOL, "paper: Eq. 1's e_ij has no distance (true adds ||p_j - p_i||, the "
        "CoHet authors' code)")

    @classmethod
    def from_model_config(cls, model_config: Mapping[str, Any]) -> HetGPPOSettings:
        """The options a built module's ``model_config`` holds (the keys given, checked when
        the config was built; RLlib's and the builder's own keys are not ours, skipped)."""
        return cls(**{k: v for k, v in model_config.items() if k in cls.specs()})


#: How beta weights r_int: "plain" (beta * r_int, the paper's Algorithm 1) or "percent"
#: (the authors' code: :func:`rllib_cohet.intrinsic.percent_scaled`).
BETA_MODES: tuple[str, ...] = ("plain", "percent")
#: The error norms of Eq. 6: "l2" (the paper's) or "mse" (the authors' code).
INTRINSIC_ERRORS: tuple[str, ...] = ("l2", "mse")

#: The variant of a run that names none (our choice: the paper's GNN policy, no r_int).
DEFAULT_VARIANT = "hetgppo"

#: CoHet variant name -> its intrinsic reward (``variant`` of
#: :func:`rllib_cohet.intrinsic.intrinsic_reward`): CoHet_team (Eq. 6) or CoHet_self.
INTRINSIC_VARIANTS: dict[str, str] = {"cohet_team": "team", "cohet_self": "self"}


@dataclass(frozen=True)
class IntrinsicSettings(Section):
    """CoHet's intrinsic reward r_int and its dynamics models (the cohet_* variants only).

    The learner stores these as ``config.learner_config_dict["cohet"]`` (a plain dict, so
    Tune can search a field, e.g. ``beta``); every consumer reads them back through
    :meth:`from_learner_config`.
    """

    SECTION: ClassVar[str] = "intrinsic"
    #: Key under ``learner_config_dict``.
    LEARNER_KEY: ClassVar[str] = "cohet"

    beta: float = setting(
        0.05, number(0),
        "our choice: untrained dynamics models give r_int of about -0.3 to -1.5 per step, "
        "so beta * r_int starts near navigation's shaped reward (the paper gives none)")
    beta_mode: str = setting(
        "plain", choice(*BETA_MODES),
        "paper: r_ext + beta * r_int ('percent': the reference code's per-fragment scaling, "
        "beta then a percentage of max |r_ext|)")
    error: str = setting("l2", choice(*INTRINSIC_ERRORS),
                         "paper: L2 norm (the reference code: MSE)")
    dynamics_lr: float = setting(1e-3, number(0, open_lo=True), "reference code")
    dynamics_hidden: int = setting(128, integer(1), "reference code")
    dynamics_epochs: int | None = setting(
        1, optional(integer(1)),
        "our choice: one pass per update (null: PPO's num_epochs, about 20% slower at 4 "
        "agents); the paper says only 'continually trained'")
    dynamics_loss_dims: list[int] | None = setting(
        None, optional(Spec("a [start, stop) pair of integers",
                            lambda v: isinstance(v, list) and len(v) == 2
                            and all(_is_int(d) for d in v))),
        "our choice: the loss over every scenario-observation dim (the reference code's "
        "navigation and reverse transport scripts: [0, 6]); r_int still compares all dims")
    variant: str = "team"
    comm_radius: float = COMM_RADIUS

    @classmethod
    def from_learner_config(cls, config: Any) -> IntrinsicSettings:
        """The settings a built config carries (``learner_config_dict["cohet"]``).

        Args:
            config: An ``AlgorithmConfig``, or one as a dict (``to_dict()``, a Tune trial's
                ``result.config``).
        """
        lcd = (config["learner_config_dict"] if isinstance(config, Mapping)
               else config.learner_config_dict)
        return cls(**lcd[cls.LEARNER_KEY])

    def learner_config(self) -> dict[str, Any]:
        """The ``learner_config_dict`` entry (every field)."""
        return {self.LEARNER_KEY: dataclasses.asdict(self)}


@dataclass(frozen=True)
class DiversitySettings(Section):
    """System Neural Diversity (SND, :mod:`rllib_cohet.diversity`) logged while training.

    Every ``snd_interval`` iterations the learner computes SND on the states of the
    iteration's first minibatch (at most ``snd_states`` of them), with the policies that
    sampled it, and the result holds ``diversity/snd`` and the per-pair matrix
    ``diversity/matrix``. Only joint policies (hetgppo, ippo) have it.
    """

    SECTION: ClassVar[str] = "diversity"
    #: Key under ``learner_config_dict`` (only when on).
    LEARNER_KEY: ClassVar[str] = "diversity"

    # snd_*: flat keyword names are unique across sections (evaluation has an ``interval``).
    snd_interval: int = setting(0, integer(0), "our choice: 0 = off (SND costs a forward of "
                                "every policy at every agent's place)")
    snd_states: int = setting(256, integer(1), "our choice: enough for a stable mean")

    @classmethod
    def from_learner_config(cls, config: Any) -> DiversitySettings:
        """The settings a built config carries (off when it carries none)."""
        lcd = (config["learner_config_dict"] if isinstance(config, Mapping)
               else config.learner_config_dict)
        return cls(**(lcd or {}).get(cls.LEARNER_KEY, {}))


@dataclass(frozen=True)
class RunnerSettings(Section):
    """Sampling and resources (RLlib's names)."""

    SECTION: ClassVar[str] = "runner"

    env_runner: str = setting(
        "batched", choice("batched", "stock"),
        "our choice: VmasEnvRunner (one joint forward per step); 'stock': RLlib's runner")
    num_env_runners: int = setting(0, integer(0), "our choice: sample in the driver")
    num_envs_per_env_runner: int = setting(60, integer(1), "our choice: 60 VMAS sub-envs")
    num_learners: int = setting(
        0, integer(0), "RLlib default: one local learner; >= 1: remote learners, data-parallel "
        "(gradients averaged, rllib_cohet.learners.gradient_all_reduce)")
    num_gpus_per_learner: float = setting(0, number(0), "RLlib default")
    num_gpus_per_env_runner: float = setting(
        0, number(0), "RLlib default (fractions share one GPU: docs/gpu.md); needed for "
        "environment.device cuda on remote EnvRunners, which Ray otherwise gives no GPU")
    seed: int | None = setting(None, optional(integer(0)), "RLlib default (unseeded)")
    callbacks: Any = setting(
        None, Spec("a dotted path 'module.ClassName' of an RLlibCallback subclass in a module on "
                   "PYTHONPATH or in the current folder, or null",
                   lambda v: v is None or isinstance(v, type)
                   or (isinstance(v, str) and "." in v.strip(".") and _module_found(v))),
        "RLlib default (none); both env runners call its episode callbacks")


@dataclass(frozen=True)
class FaultToleranceSettings(Section):
    """Restarting crashed remote EnvRunners (``PPOConfig.fault_tolerance``) and lost trials.

    A crashed runner is recreated and gets the current weights (its state is only its
    module's weights and its env). A trial whose process dies (its node lost, an OOM kill, an
    exception) is restarted by Tune from its last checkpoint, on any node with room
    (``max_trial_failures``: ``tune.FailureConfig(max_failures=...)``; docs/cluster.md).
    """

    SECTION: ClassVar[str] = "fault_tolerance"

    restart_failed_env_runners: bool = setting(True, BOOL, "RLlib default")
    ignore_env_runner_failures: bool = setting(False, BOOL, "RLlib default")
    max_num_env_runner_restarts: int = setting(1000, integer(0), "RLlib default")
    delay_between_env_runner_restarts_s: float = setting(
        5.0, number(0), "our choice (RLlib: 60 s): a runner restarts in seconds")
    max_trial_failures: int = setting(
        3, integer(-1), "our choice (Tune: 0, a lost node ends its trials): a trial restarts "
        "from its last checkpoint up to 3 times; -1: no limit")

    def env_runners(self) -> dict[str, Any]:
        """``PPOConfig.fault_tolerance`` arguments (every key but Tune's ``max_trial_failures``)."""
        return {k: v for k, v in dataclasses.asdict(self).items() if k != "max_trial_failures"}


#: Added to the training seed to give the evaluation env's seed when ``evaluation.seeds`` is
#: null: RLlib's own rule for evaluation EnvRunners (``seed + 1e6``), so the evaluation
#: episodes' initial states never repeat a training env's (those use seed + 0 .. seed + R).
EVALUATION_SEED_OFFSET = 1_000_000
#: The absolute metric's episodes per evaluation episode when ``absolute_episodes`` is null
#: (Gorsane et al., NeurIPS 2022: the best policy re-evaluated with 10x the episodes).
ABSOLUTE_EPISODES_FACTOR = 10


@dataclass(frozen=True)
class EvaluationSettings(Section):
    """Held-out evaluation during training and the absolute metric at the end.

    Every ``interval`` training iterations RLlib's evaluation EnvRunner (one, in the
    algorithm's process: ``evaluation_num_env_runners=0``; our batched runner) runs
    ``episodes`` episodes at once, one per VMAS sub-env, with deterministic actions (the
    Gaussian's mean) on envs seeded apart from training's. Its results are RLlib's usual
    ``evaluation/env_runners/...`` keys, plus ``episode_returns``: the per-episode team
    returns (the values marl-eval wants). The absolute metric (``rllib evaluate --out``, or
    ``write_json``) re-evaluates the best checkpoint with ``absolute_episodes`` episodes
    (Gorsane et al., NeurIPS 2022, "Towards a Standardised Performance Evaluation Protocol
    for Cooperative MARL"). ``interval: 0`` (the default) turns evaluation off and builds no
    evaluation runner.
    """

    SECTION: ClassVar[str] = "evaluation"

    interval: int = setting(
        0, integer(0), "our choice: off (0); n >= 1: every n training iterations")
    episodes: int = setting(
        32, integer(1), "Gorsane et al. 2022: 32 episodes per evaluation (one per sub-env)")
    seeds: int | None = setting(
        None, optional(integer(0)),
        f"RLlib's rule: null = the training seed (environment.seed, else runner.seed) + "
        f"{EVALUATION_SEED_OFFSET:_}, "
        "disjoint from training's envs; unseeded training: unseeded")
    deterministic: bool = setting(
        True, BOOL, "Gorsane et al. 2022: the policy's mean action (explore=False)")
    absolute_episodes: int | None = setting(
        None, optional(integer(1)),
        f"Gorsane et al. 2022: null = {ABSOLUTE_EPISODES_FACTOR} x episodes")
    write_json: bool = setting(
        False, BOOL, "our choice: rllib train writes marl_eval.json in each trial folder "
        "when true (interval >= 1 needed)")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | None,
                     **derived: Any) -> EvaluationSettings:
        settings = super().from_mapping(data, **derived)
        settings._require(settings.enabled or not settings.write_json, "interval",
                          "an integer >= 1 when evaluation.write_json is true (0 is off)")
        return settings

    @property
    def enabled(self) -> bool:
        """Whether evaluation runs (``interval >= 1``)."""
        return self.interval > 0

    @property
    def absolute(self) -> int:
        """Episodes of the absolute metric (``absolute_episodes``, else 10 x ``episodes``)."""
        if self.absolute_episodes is not None:
            return self.absolute_episodes
        return ABSOLUTE_EPISODES_FACTOR * self.episodes

    def env_seed(self, training_seed: int | None) -> int | None:
        """The evaluation env's seed: ``seeds``, else training seed + 1e6 (None: unseeded)."""
        if self.seeds is not None:
            return self.seeds
        return None if training_seed is None else training_seed + EVALUATION_SEED_OFFSET


#: Marks a PPO key whose default is RLlib's own (not passed to ``PPOConfig.training``).
RLLIB_DEFAULT: Any = None


@dataclass(frozen=True)
class PPOSettings(Section):
    """PPO's keys (``PPOConfig.training`` arguments, RLlib's names), in ``config:``.

    The batch sizes default to a laptop-sized run; the paper used 60000 env steps per
    iteration (``train_batch_size_per_learner``), minibatch 4096 and 40-45 epochs.
    """

    SECTION: ClassVar[str] = "config"

    gamma: float = setting(0.99, PROBABILITY, "reference code")
    lambda_: float = setting(0.9, PROBABILITY, "reference code")
    clip_param: float = setting(0.2, number(0, open_lo=True), "reference code")
    lr: Any = setting(5e-5, number_or_schedule(number(0, open_lo=True)), "reference code")
    vf_clip_param: float = setting(
        math.inf, number(0, open_lo=True), "our choice: VMAS returns are not normalised")
    use_kl_loss: bool = setting(False, BOOL, "reference code (plain clipped PPO)")
    entropy_coeff: Any = setting(0.0, number_or_schedule(number(0)), "RLlib default")
    train_batch_size_per_learner: int = setting(6000, integer(1), "our choice (laptop)")
    minibatch_size: int = setting(1000, integer(1), "our choice (laptop)")
    num_epochs: int = setting(10, integer(1), "our choice (laptop)")
    vf_loss_coeff: float = setting(RLLIB_DEFAULT, number(0), "RLlib default")
    kl_coeff: float = setting(RLLIB_DEFAULT, number(0), "RLlib default")
    kl_target: float = setting(RLLIB_DEFAULT, number(0, open_lo=True), "RLlib default")
    use_critic: bool = setting(RLLIB_DEFAULT, BOOL, "RLlib default")
    use_gae: bool = setting(RLLIB_DEFAULT, BOOL, "RLlib default")
    grad_clip: float | None = setting(
        RLLIB_DEFAULT, optional(number(0, open_lo=True)), "RLlib default")
    grad_clip_by: str = setting(
        RLLIB_DEFAULT, choice("value", "norm", "global_norm"), "RLlib default")
    shuffle_batch_per_epoch: bool = setting(RLLIB_DEFAULT, BOOL, "RLlib default")

    def training(self) -> dict[str, Any]:
        """``PPOConfig.training`` arguments: every key not left to RLlib's default."""
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not RLLIB_DEFAULT}


@dataclass(frozen=True)
class RunSettings:
    """Every setting of one run: the scenario, the variant and one object per section.

    Build it with :meth:`create`, which resolves what the sections leave open (the policy
    under a CoHet variant, the communication radius, CoHet's variant) and checks the
    combinations; :func:`rllib_cohet.config.build_ppo_config` turns it into a
    ``PPOConfig``.

    Attributes:
        scenario: The VMAS scenario.
        variant: A policy ("hetgppo", "ippo") or a CoHet variant ("cohet_team",
            "cohet_self") on top of ``policy.name``.
        environment, policy, intrinsic, runner, fault_tolerance, ppo, evaluation, diversity:
            The sections (``intrinsic`` is ``None`` without an intrinsic reward).
        network: ``policy.model_config`` checked as HetGPPO's network options (``None``:
            the policy is not one of :data:`HETGPPO_POLICIES`).
    """

    scenario: str
    variant: str
    environment: EnvSettings
    policy: PolicySettings
    intrinsic: IntrinsicSettings | None
    runner: RunnerSettings
    fault_tolerance: FaultToleranceSettings
    ppo: PPOSettings
    network: HetGPPOSettings | None = None
    evaluation: EvaluationSettings = field(default_factory=EvaluationSettings)
    diversity: DiversitySettings = field(default_factory=DiversitySettings)

    #: Section classes by the keyword :meth:`create` takes them under.
    SECTIONS: ClassVar[dict[str, type[Section]]] = {
        "environment": EnvSettings, "policy": PolicySettings, "intrinsic": IntrinsicSettings,
        "runner": RunnerSettings, "fault_tolerance": FaultToleranceSettings,
        "ppo": PPOSettings, "evaluation": EvaluationSettings, "diversity": DiversitySettings,
    }

    @classmethod
    def create(cls, scenario: str | None = None, variant: str | None = None,
               **sections: Mapping[str, Any] | None) -> RunSettings:
        """The run's settings from one mapping per section (keywords: :data:`SECTIONS`).

        ``scenario`` and ``variant`` default to ``EnvSettings.scenario`` and
        :data:`DEFAULT_VARIANT`.

        Raises:
            ExperimentError: A bad key or value, or a setting the variant does not use.
        """
        unknown = sorted(set(sections) - set(cls.SECTIONS))
        if unknown:
            raise ExperimentError(f"unknown settings sections {unknown}; "
                                  f"valid: {sorted(cls.SECTIONS)}")
        scenario, variant = scenario or EnvSettings.scenario, variant or DEFAULT_VARIANT
        given = {name: dict(sections.get(name) or {}) for name in cls.SECTIONS}
        policy = PolicySettings.from_mapping(given["policy"])
        intrinsic = None
        if variant in INTRINSIC_VARIANTS:
            policy = dataclasses.replace(policy, name=policy.name or "hetgppo")
            intrinsic = IntrinsicSettings.from_mapping(
                given["intrinsic"], variant=INTRINSIC_VARIANTS[variant],
                comm_radius=policy.radius(scenario))
        else:
            if given["intrinsic"]:
                raise ExperimentError(
                    f"intrinsic.{next(iter(given['intrinsic']))} only applies to the CoHet "
                    f"variants {list(INTRINSIC_VARIANTS)}, not to variant {variant!r}; "
                    f"remove it")
            if policy.name not in (None, variant):
                raise ExperimentError(f"policy.name {policy.name!r}: variant {variant!r} is a "
                                      f"policy itself; remove policy.name")
            policy = dataclasses.replace(policy, name=variant)
        network = (HetGPPOSettings.from_mapping(policy.model_config)
                   if policy.name in HETGPPO_POLICIES else None)
        return cls(
            scenario=scenario, variant=variant,
            environment=EnvSettings.from_mapping(given["environment"], scenario=scenario),
            policy=policy, intrinsic=intrinsic,
            runner=RunnerSettings.from_mapping(given["runner"]),
            fault_tolerance=FaultToleranceSettings.from_mapping(given["fault_tolerance"]),
            ppo=PPOSettings.from_mapping(given["ppo"]), network=network,
            evaluation=EvaluationSettings.from_mapping(given["evaluation"]),
            diversity=DiversitySettings.from_mapping(given["diversity"]),
        )

    @classmethod
    def from_keywords(cls, scenario: str | None = None, variant: str | None = None,
                      **settings: Any) -> RunSettings:
        """:meth:`create` from flat keywords: each names a field of exactly one section.

        ``policy=`` is ``policy.name``. E.g. ``from_keywords("navigation", "cohet_team",
        beta=0.1, max_steps=50, seed=0, lr=1e-4)``.
        """
        owner = {key: name for name, section in cls.SECTIONS.items()
                 for key in section.specs() if (name, key) != ("policy", "name")}
        owner["policy"] = "policy"
        sections: dict[str, dict[str, Any]] = {}
        for key, value in settings.items():
            if key not in owner:
                match = difflib.get_close_matches(key, list(owner), n=1)
                hint = f"did you mean {match[0]!r}?" if match else f"valid: {sorted(owner)}"
                raise ExperimentError(f"unknown setting {key!r}; {hint}")
            sections.setdefault(owner[key], {})["name" if key == "policy" else key] = value
        return cls.create(scenario, variant, **sections)
