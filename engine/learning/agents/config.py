"""Everything that varies between agents of one kind, in one dataclass."""

from __future__ import annotations

from dataclasses import dataclass, field

from .actor_critic import ActorCriticConfig
from .sarsa import SarsaConfig
from ..features import FaceFeatureConfig


@dataclass(frozen=True)
class AgentConfig:
    sarsa: SarsaConfig = field(default_factory=SarsaConfig)
    actor_critic: ActorCriticConfig = field(default_factory=ActorCriticConfig)
    face: FaceFeatureConfig = field(default_factory=FaceFeatureConfig)
    #: Grip actions relative to the grip held (keep, next, the one after…)
    #: instead of absolute: "keep" is then an action the agent can learn to
    #: take to wait for the user's face, and "next" a search that carries
    #: from object to object. The task still receives grip_k.
    relative_grips: bool = False
    #: Add to the state a one-hot of (at the station or not) × (steps since
    #: the grip last changed, capped here; 0 = no such features): the agent
    #: can learn how long this user's face takes to react.
    history: int = 0
    #: A waiting rule: at the station, after every grip change (and at the
    #: start of an episode), only re-selecting the held grip is allowed for
    #: this many steps, so the user's face has time to react (§5.2.3: the
    #: agent may repeat an action so the user can respond). 0: no rule.
    wait_steps: int = 0
    #: Face agents only: also see what the task agent sees (object and grip
    #: one-hots). The thesis' face agent sees the face alone.
    task_features: bool = False
    #: Sarsa only (``SarsaWithCritic``): "beside", also learn a state-value
    #: critic (with the actor-critic's critic settings); "shaping", and learn
    #: from the reward shaped by it (how the tuned transfer hands a critic
    #: over). "none": no critic.
    sarsa_critic: str = "none"
    #: Face agents with task features, Sarsa only: above 0, the face features
    #: take this step size over their own active features, and the rest
    #: (task, history) ``sarsa.alpha`` over theirs, instead of sharing one α
    #: over all of them. The rest then learns as fast as in the task agent,
    #: and a face that carries nothing no longer slows it down. 0: shared.
    face_alpha: float = 0.0
    #: Face agents with face.tiling=pca: "wait" (``tuned``) learns for each
    #: user how late the face tells the right grip (``FaceEvidence``, from
    #: the agent's own episodes), and waits that long when it is shorter than
    #: ``wait_steps``; until the face has told the grip, ``wait_steps``.
    #: "none": the wait is always ``wait_steps``. The face is used either way.
    adapt_to_face: str = "none"
    #: Face agents: "full", the face always has its say (the thesis');
    #: "earned" (Sarsa), the agent acts as the task agent would until the face
    #: predicts this user's presses better than the task features alone
    #: (``EarnedFaceSarsa``, ``FaceForecast``); "told", the same but the face
    #: has its say until the wait's evidence (``adapt_to_face=wait``) is in
    #: and has seen it tell the grip at no step (``FaceEvidence.say``; the
    #: actor-critic's actor then learns from a task-only critic,
    #: ``EarnedFaceActorCritic``); without that evidence, the task features
    #: or with a shaping critic, "full".
    face_say: str = "full"
    #: With ``face_say=told``, above 0: a face that has lost its say gets it
    #: back only when it beats the base rate by this margin (nats a trial)
    #: at some k, more than the ``SAY_MARGIN`` it keeps it by. 0: the same margin.
    say_regain: float = 0.0
    #: With ``face_say`` told or earned, Sarsa, above 0: the exploration rate
    #: while the face has no say (the task agent's). 0: ``sarsa.epsilon``.
    say_epsilon: float = 0.0
    #: Face agents: above 0, the face features are learned apart for each
    #: of 0..face_since steps since the grip changed at the station, and
    #: away from it: a face that still shows the last grip is told apart
    #: from one that shows this one. 0: one set of face weights.
    face_since: int = 0
    #: With ``adapt_to_face``, above 0: no wait (``wait_steps``) with a user
    #: whose presses on the tick after a waited step pass this rate, a user
    #: who presses at an agent that dwells at the station. 0: no such limit.
    wait_presses: float = 0.0
    #: With ``adapt_to_face``: no wait for a face that has told the grip at no
    #: k, once this user's presses come on the first step away from the
    #: station (``FaceEvidence.finger_lag``): a wrong trip costs them less
    #: than the wait. False: such a face is waited for ``wait_steps``.
    wait_finger: bool = False
    #: With ``adapt_to_face`` and ``relative_grips`` (else nothing), Sarsa: when the learned wait
    #: gets shorter, the steps it frees take the values the first step that
    #: was free has learned for every action but keep (``Agent._carry_wait``),
    #: instead of the untried 0 that beats every learned (negative) value.
    wait_carry: bool = False
    #: Face agents: what of the person's body language is in the state
    #: (``engine.sensor.modalities``), comma-separated: "face" (the
    #: thesis'), or more ("face,head,motion"). Each modality beyond the face
    #: is its own part of the face's features, read on this user's scale.
    modalities: str = "face"
    #: With ``face_alpha``: each modality's step size beyond the face (0: ``face_alpha``).
    modality_alpha: float = 0.0

    @property
    def body_modalities(self) -> tuple[str, ...]:
        """The modalities read beside the face's landmarks."""
        return tuple(m for m in self.modalities.split(",") if m != "face")

    def __post_init__(self) -> None:
        from ...sensor.modalities import parse_modalities

        # canonical: the registry's order, so two spellings are one setting
        object.__setattr__(self, "modalities", ",".join(parse_modalities(self.modalities)))
        if "face" not in self.modalities.split(","):
            raise ValueError(f"modalities={self.modalities}: the face is always read (its landmarks are the "
                             "state every face agent starts from); expected face plus others, like face,head")
        if self.adapt_to_face not in ("none", "wait"):
            raise ValueError(f"adapt_to_face must be 'none' or 'wait', got {self.adapt_to_face!r}")
        if self.face_say not in ("full", "earned", "told"):
            raise ValueError(f"face_say must be 'full', 'earned' or 'told', got {self.face_say!r}")
        if self.sarsa_critic not in ("none", "beside", "shaping"):
            raise ValueError(f"sarsa_critic must be 'none', 'beside' or 'shaping', got {self.sarsa_critic!r}")
        for name in ("wait_steps", "history", "face_alpha", "face_since", "wait_presses", "modality_alpha",
                     "say_regain", "say_epsilon"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be 0 or more, got {getattr(self, name)}")
