"""rsl-rl's PPO with the actor's and the critic's steps kept apart (plugged in through ``algorithm.class_name``),
and an optional teacher term.

rsl-rl 5.5.1 trains actor and critic with one Adam at one learning rate, which its adaptive schedule sets from
the actor's KL alone: an update that moves the policy too far also slows the critic, and a quiet policy speeds
it up, up to rsl-rl's bounds of 1e-5 and 1e-2. Here the critic has an Adam of its own at a fixed rate
(``critic_learning_rate``), and the schedule's rate is held within ``learning_rate_bounds``. With
``teacher_coef`` > 0 each mini-batch's loss also holds the actor's cross-entropy to a teacher's action
(:class:`TeacherLoss`). Everything else, the update loop included, is rsl-rl's.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch
from rsl_rl.algorithms import PPO
from rsl_rl.utils import unpad_trajectories

from tihdp.learn.models import NO_LABEL, TEACHER_GROUP


class ActorCriticOptimizer:
    """Two Adams behind the one optimiser interface rsl-rl's PPO uses.

    ``param_groups`` are the actor's, so that the adaptive schedule sets the actor's rate only; ``zero_grad``,
    ``step``, ``state_dict`` and ``load_state_dict`` cover both.
    """

    def __init__(self, actor_params: Iterable, critic_params: Iterable, lr: float, critic_lr: float):
        self.actor = torch.optim.Adam(actor_params, lr=lr)
        self.critic = torch.optim.Adam(critic_params, lr=critic_lr)

    @property
    def param_groups(self) -> list[dict]:
        """The actor's parameter groups (rsl-rl writes the scheduled rate into them)."""
        return self.actor.param_groups

    def zero_grad(self, set_to_none: bool = True) -> None:
        self.actor.zero_grad(set_to_none=set_to_none)
        self.critic.zero_grad(set_to_none=set_to_none)

    def step(self) -> None:
        self.actor.step()
        self.critic.step()

    def state_dict(self) -> dict:
        return {"actor": self.actor.state_dict(), "critic": self.critic.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])


class TeacherLoss:
    """The actor's cross-entropy to a teacher's action, -log pi(a_teacher | o), averaged over the mini-batch's
    samples that the teacher labels (:data:`NO_LABEL` where it does not).

    The teacher's action is stored with the rollout as the observation group :data:`TEACHER_GROUP`, which no
    network reads. rsl-rl's PPO adds one auxiliary actor loss per mini-batch, ``mirror_loss_coeff *
    compute_loss(actor, batch, n)``, through the interface of its symmetry extension; this class implements that
    interface (without augmenting the batch), so the update loop stays rsl-rl's own. The actor's distribution is
    the one of the mini-batch's forward pass that PPO has just run.
    """

    use_data_augmentation = False
    use_mirror_loss = True

    def __init__(self, coef: float):
        self.mirror_loss_coeff = float(coef)

    def augment_batch(self, batch, original_batch_size: int) -> None:
        """Leave the mini-batch as it is."""

    def compute_loss(self, actor, batch, original_batch_size: int) -> torch.Tensor:
        """The mean of -log pi(teacher's action) over the mini-batch's labelled samples (0 if none is)."""
        teacher = batch.observations[TEACHER_GROUP][:original_batch_size]
        if actor.is_recurrent:  # padded trajectories, as the recurrent actor's output is not
            teacher = unpad_trajectories(teacher, batch.masks)
        labelled = (teacher != NO_LABEL).squeeze(-1)
        log_prob = actor.get_output_log_prob(torch.where(teacher == NO_LABEL, 0, teacher))
        return -(log_prob * labelled).sum() / labelled.sum().clamp(min=1)


class SplitPPO(PPO):
    """:class:`rsl_rl.algorithms.PPO` with :class:`ActorCriticOptimizer` and a bounded scheduled rate.

    Args:
        critic_learning_rate: The critic's fixed Adam rate.
        learning_rate_bounds: ``(low, high)`` for the actor's rate under the adaptive schedule.
        teacher_coef: Weight of :class:`TeacherLoss` (0: none); the observations then hold :data:`TEACHER_GROUP`.
        *args, **kwargs: rsl-rl's PPO arguments.
    """

    def __init__(self, *args, critic_learning_rate: float = 3e-4,
                 learning_rate_bounds: tuple[float, float] = (1e-5, 1e-2), teacher_coef: float = 0.0, **kwargs):
        low, high = learning_rate_bounds
        if not 0.0 < low <= high:
            raise ValueError(f"learning_rate_bounds must satisfy 0 < low <= high (got {learning_rate_bounds})")
        self.learning_rate_bounds = (float(low), float(high))
        super().__init__(*args, **kwargs)
        self.optimizer = ActorCriticOptimizer(self.actor.parameters(), self.critic.parameters(),
                                              self.learning_rate, critic_learning_rate)
        if teacher_coef < 0:
            raise ValueError(f"teacher_coef must be >= 0 (got {teacher_coef})")
        if teacher_coef > 0:
            self.symmetry = TeacherLoss(teacher_coef)

    def update(self) -> dict[str, float]:
        """rsl-rl's update; the teacher term's mean is reported as ``teacher``."""
        loss = super().update()
        if isinstance(self.symmetry, TeacherLoss):
            loss["teacher"] = loss.pop("symmetry")
        return loss

    @property
    def learning_rate(self) -> float:
        """The actor's rate; every value rsl-rl's schedule assigns is held within ``learning_rate_bounds``."""
        return self._learning_rate

    @learning_rate.setter
    def learning_rate(self, value: float) -> None:
        low, high = self.learning_rate_bounds
        self._learning_rate = min(max(float(value), low), high)
