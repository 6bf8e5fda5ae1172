"""Attention, Eq. 4 to 7: bottom-up salience of every sensed item plus the character's
top-down interest; the focus is the argmax.  With `memory.enabled`, `Attention` adds what the
paper leaves for later: remembered items, surprise, habituation, fixations and curiosity.

The items come from every registered sense (`app/senses/registry.py`), each with the bottom-up
pull its sense gives it: visual items (Eq. 5) by their optical flow, touch items (Eq. 6) by
pressure, k_P p.  Every item also gets the top-down attention the character AI gives its label.
Everything is vectorised over the items.  Percepts arrive as a mapping kind -> percept in the
registry's order; with memory on, vision and touch (the paper's senses) must be among them.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from itertools import compress, filterfalse, repeat

import numpy as np

from app.config import AttentionConfig, MemoryConfig, SceneConfig
from app.memory import WorkingMemory
from app.senses.items import Percept, SensedItems
from app.senses.touch import TOUCH, TouchPercept
from app.senses.vision import VISUAL, VisualPercept, optical_flow

#: The kind of the remembered items that `Attention` adds to the sensed ones.
MEMORY = "memory"
__all__ = ["MEMORY", "TOUCH", "VISUAL", "Attention", "AttentionState", "attend", "optical_flow"]
#: Body parts whose touches on the attended thing are its own act (reaching, grasping, holding).
OWN_ACT_PARTS = ("hand", "lower_arm")


@dataclass(frozen=True)
class AttentionState:
    """Every sensed item with its attention; `focus` indexes the winner (-1: nothing sensed).

    names, kinds, parts ("" for visual items), labels: (K,) tuples;
    a_bot, a_top (K,); target (K, 3) where the item is (the seen body, or the toucher);
    size (K,) the item's bounding radius as seen (0 for touches);
    visible (K,) the visible fraction of a visual item (1 for other kinds);
    familiarity (K,) 0 new ... 1 fully habituated; surprise (K,) the part of a_bot that
    prediction error and novelty add (both all zeros where memory is off).
    """

    names: tuple[str, ...]
    kinds: tuple[str, ...]
    parts: tuple[str, ...]
    labels: tuple[str, ...]
    a_bot: np.ndarray
    a_top: np.ndarray
    target: np.ndarray
    size: np.ndarray
    focus: int
    visible: np.ndarray | None = None
    familiarity: np.ndarray | None = None
    surprise: np.ndarray | None = None

    def column(self, name: str) -> np.ndarray:
        """visible, familiarity or surprise per item, (K,), with its default where unset."""
        value = getattr(self, name)
        if value is not None:
            return value
        return np.ones(len(self.names)) if name == "visible" else np.zeros(len(self.names))

    @property
    def total(self) -> np.ndarray:
        """A_bot + A_top per item, (K,)."""
        return self.a_bot + self.a_top

    def key(self, i: int) -> tuple[str, str, str]:
        """Identity of item i across ticks: (kind, name, part)."""
        return (self.kinds[i], self.names[i], self.parts[i])

    @property
    def focus_key(self) -> tuple[str, str, str] | None:
        """Identity of the focus, or None."""
        return self.key(self.focus) if self.focus >= 0 else None


def _each(function: Callable[[str], object], values: tuple[str, ...], dtype: type) -> np.ndarray:
    """function(v) for every v of a tuple of names, kinds or labels, (K,) of dtype."""
    return np.fromiter(map(function, values), dtype, len(values))


def _looked_up(table: Mapping[str, float], names: tuple[str, ...]) -> np.ndarray:
    """table[n] for every name, 0 for a name not in it, (K,)."""
    return np.fromiter(map(table.get, names, repeat(0.0)), float, len(names))


def habituation_gain(familiarity: np.ndarray, memory: MemoryConfig) -> np.ndarray:
    """The share of its pull a thing keeps at familiarity h (K,): 1 - depth h^onset, so a short
    look hardly tires and a long one does."""
    return 1.0 - memory.habituation_depth * familiarity ** memory.habituation_onset


def sensed_items(percepts: Mapping[str, Percept], config: AttentionConfig) -> SensedItems:
    """Every sense's items, one sense after another in the order of `percepts`."""
    return SensedItems.joined([percept.items(config) for percept in percepts.values()])


def attend(percepts: Mapping[str, Percept], config: AttentionConfig, interests: Mapping[str, float],
           previous: tuple[str, str, str] | None = None) -> AttentionState:
    """Eq. 4 and 7: score every sensed item and pick the focus (the previous one wins ties within
    `focus_hysteresis`)."""
    items = sensed_items(percepts, config)
    names, kinds, parts, labels = items.names, items.kinds, items.parts, items.labels
    a_top = np.asarray([interests.get(label, 0.0) for label in labels], dtype=float)
    # A resting touch by a known thing (top-down interest below zero: the table under its arms)
    # is expected, so it is no news however sharp the edge (Eq. 6 applies to the rest).
    expected = items.resting & (a_top < 0.0)
    a_bot = np.where(expected, 0.0, items.pull)
    target, size = items.target, items.size
    focus = -1
    if len(names):
        score = a_bot + a_top
        if previous is not None:
            for i in range(len(names)):
                if (kinds[i], names[i], parts[i]) == previous:
                    score = score.copy()
                    score[i] += config.focus_hysteresis
                    break
        focus = int(np.argmax(score))
    return AttentionState(names, kinds, parts, labels, a_bot, a_top, target, size, focus, items.visible)


class Attention:
    """Eq. 4 to 7 over the sensed and the remembered items, tick after tick.

    With memory off this is `attend` with the previous focus carried over (the paper's model).
    With it on:
    - remembered objects no longer sensed are items of kind "memory" at their predicted
      position, keeping a fading share of their interest and of the flow their predicted motion
      would show (`memory.weight`, `memory.give_up`);
    - a_bot gains k_U x surprise (the forward model's error beyond the usual, m/s) and a
      novelty bonus for things first sensed lately;
    - familiarity h (0 new ... 1 habituated) grows while an object is the focus (`bore_time`)
      and fades while it is not (`recover_time`); a surprise above `change_surprise` or a new
      touch resets it; an item's pull (a_bot and positive a_top) is scaled by
      1 - habituation_depth * h^habituation_onset (a few seconds hardly tire, 20 s do);
    - touch adapts: a resting touch's pressure pull, or that of its own hand on the thing it
      attends (`OWN_ACT_PARTS`), fades over `touch_adapt` s from the start of its bout, so a paw
      lying on an apple is felt at first, then no longer draws the eyes; its own hand meeting
      a thing it attended within `own_reach` s (a reach goes on while the eyes glance away) is no
      news (it neither makes it new nor interrupts a fixation);
    - a seen thing's flow is held, fading over `flow_hold` s, so a wave does not lose its pull at
      each turn of the hand, where its speed passes through zero;
    - a focus (the same thing, however sensed) is kept for `min_dwell` unless a new touch (its
      toucher not felt for `retouch` s) or a surprise above `interrupt_surprise` interrupts;
      the item just left for another seen or remembered one is damped by `ior`, fading over
      `ior_time` (inhibition of return);
    - curiosity: every thing in view gains `curiosity` x (1 - h), so the unfamiliar draws the
      eyes from the long-watched; and when nothing new moves (habituated a_bot below `quiet`)
      and one object has held the focus for `patience` x (1 - h)^`boredom` (h: its familiarity
      when this look at it began, so later looks are shorter; a change of it starts a fresh
      look), the creature glances at the most attractive other thing in view for `glance` /
      (1 - h)^`boredom` seconds (at most 4 x `glance`: the more familiar what it leaves, the
      longer it looks elsewhere); the glanced thing gains `glance_pull` bottom-up, so that
      Rule 1 turns the eyes to it (a new touch or a change, a surprise above `change_surprise`,
      cuts the glance short).
    """

    def __init__(self, config: AttentionConfig, memory: MemoryConfig, scene: SceneConfig) -> None:
        self.config, self.memory_config = config, memory
        self.memory = WorkingMemory(memory, scene)
        self.previous: tuple[str, str, str] | None = None
        self.familiar: dict[str, float] = {}
        self.left_at: dict[str, float] = {}
        self._felt_at: dict[str, float] = {}       # toucher -> when it was last felt (news only)
        self._contact_since: dict[str, float] = {}  # toucher -> when its present bout of touching began
        self._own_bout: dict[str, bool] = {}        # toucher -> its present bout began as its own act
        self._attended_at: dict[str, float] = {}   # thing -> when it was last the focus
        self._flow_held: dict[str, tuple[float, float]] = {}  # seen thing -> (held flow, when)
        self._changed_at = 0.0      # when the focus last moved to another thing
        self._held_since = 0.0      # when the focused object last changed
        self._held_familiar = 0.0   # the focused object's familiarity then
        self._glance: str | None = None  # what a curious look goes to, until _glance_until
        self._glance_until = 0.0
        self._t: float | None = None

    def _held_flow(self, t: float, pull: np.ndarray, seen_rows: np.ndarray, seen: Sequence[str]) -> np.ndarray:
        """pull (K,) with each seen thing's flow held: at least what it showed, fading over
        `flow_hold` s since, so a wave's pull lasts through the turns of the hand."""
        if not len(seen):
            return pull
        last, when = np.asarray(list(map(self._flow_held.get, seen, repeat((0.0, t)))), dtype=float).T
        now = np.maximum(pull[seen_rows], last * np.exp((when - t) / self.memory_config.flow_hold))
        self._flow_held.update(zip(seen, zip(now.tolist(), repeat(t)), strict=False))
        out = pull.copy()
        out[seen_rows] = now
        return out

    def reconfigure(self, config: AttentionConfig, memory: MemoryConfig) -> None:
        """New tuning; what is remembered and familiar carries on."""
        self.config, self.memory_config = config, memory
        self.memory.config = memory

    def update(self, t: float, percepts: Mapping[str, Percept], interests: Mapping[str, float]) -> AttentionState:
        """Score every sensed (and, with memory, remembered) item at time t and pick the focus.

        With memory, what is seen and what is felt have rules of their own (surprise, curiosity,
        glances; new touches, adaptation); the items of any other sense are scored as in `attend`,
        with habituation, fixations and inhibition of return."""
        if not self.memory_config.enabled:
            state = attend(percepts, self.config, interests, self.previous)
            self.previous = state.focus_key
            return state
        config, mc = self.config, self.memory_config
        visual, touch = percepts[VISUAL], percepts[TOUCH]
        assert isinstance(visual, VisualPercept) and isinstance(touch, TouchPercept)
        dt = 0.0 if self._t is None else t - self._t
        self._t = t
        surprise_v, novelty_v = self.memory.observe(t, visual, touch)
        recall = self.memory.recall(t)
        items = sensed_items(percepts, config)
        names = items.names + recall.names
        ns, nm = len(items.names), len(recall.names)
        kinds = items.kinds + (MEMORY,) * nm
        parts = items.parts + ("",) * nm
        labels = items.labels + recall.labels
        # Per-item lookups below are C-level passes (map over the tuples), not Python loops.
        seen_rows = np.flatnonzero(_each(VISUAL.__eq__, kinds, bool))  # (nv,) the visual rows, in order
        felt_rows = np.flatnonzero(_each(TOUCH.__eq__, kinds, bool))   # (nt,) the touch rows, in order
        nv = len(seen_rows)
        lut = {label: interests.get(label, 0.0) for label in set(labels)}  # a few labels, many items
        top = _each(lut.__getitem__, labels, float)
        # A resting touch by a known thing (the table under its arms) is no news, as in `attend`.
        expected_all = items.resting & (top[:ns] < 0.0)
        expected = expected_all[felt_rows]
        # A touch is new when its toucher was not felt for `retouch` s: a shaken hand bumping a paw
        # again and again is one bout of touching, not news every time.
        # What its own hands meet on the thing it attends (reaching for it, holding it) is expected
        # too, like a resting touch: the outcome of its own act, not news.
        # A bout that begins so stays its own until the contact breaks for `retouch` s.
        focus_name = self.previous[1] if self.previous is not None else None
        felt = {o for o, known in zip(touch.others, expected, strict=True) if not known}  # not the table
        begun = {o for o in felt if t - self._felt_at.get(o, -np.inf) > mc.retouch}
        for o, part, held in zip(touch.others, touch.parts, touch.gripped, strict=True):
            if o in begun:
                self._contact_since[o] = t
                # a visitor taking its hand is not its own act, though its hand meets the visitor's
                self._own_bout[o] = (t - self._attended_at.get(o, -np.inf) <= mc.own_reach
                                     and part.startswith(OWN_ACT_PARTS) and not held)
        self._felt_at.update({o: t for o in felt})
        own = np.asarray([self._own_bout.get(o, False) for o in touch.others], dtype=bool)
        new_touch = {o for o in begun if not self._own_bout[o]}
        for name in new_touch:
            self.familiar[name] = 0.0  # a change makes an object new again: a touch not there before
        # Touch adapts: a resting touch (a paw lying on an apple, a hand it holds) presses on and
        # stops drawing the eyes by its pressure within about `touch_adapt` s; a push goes on pulling.
        bout = np.asarray([t - self._contact_since.get(o, t) for o in touch.others])
        adapt = np.ones(ns)
        adapt[felt_rows] = np.where(touch.resting | own, np.exp(-bout / mc.touch_adapt), 1.0)
        # a remembered thing draws the eyes by the motion expected of it, with the share of its
        # interest it keeps: an apple carried out of sight pulls as it did while seen
        recalled = optical_flow(recall.pos, recall.vel, np.zeros_like(recall.vel), visual.eyes.position, config)
        pull = self._held_flow(t, items.pull, seen_rows, visual.names) if mc.flow_hold > 0.0 else items.pull
        flow = np.concatenate([np.where(expected_all, 0.0, pull * adapt), recalled * recall.weight])
        extra = np.zeros(ns + nm)
        extra[seen_rows] = config.k_U * surprise_v + mc.novelty * novelty_v
        top[ns:] *= recall.weight
        changed = surprise_v > mc.change_surprise
        for name in compress(visual.names, changed.tolist()):  # a surprise makes an object new again
            self.familiar[name] = 0.0
        if focus_name in new_touch or (focus_name in visual.names
                                       and surprise_v[visual.names.index(focus_name)] > mc.change_surprise):
            self._held_since, self._held_familiar = t, 0.0  # the watched thing changed: a fresh look at it
        h = _looked_up(self.familiar, names)
        gain = habituation_gain(h, mc)
        a_bot = (flow + extra) * gain
        a_top = np.where(top > 0.0, top * gain, top)
        score = a_bot + a_top
        held = t - self._held_since
        is_seen = np.zeros(len(names), dtype=bool)
        is_seen[seen_rows] = True
        in_view = is_seen & (top >= 0.0)
        score = score + in_view * mc.curiosity * (1.0 - h)  # the unfamiliar things in view draw the eyes
        news = extra.copy()  # surprise and novelty: what may cut a fixation or a glance short
        # a glance ends at a new touch or a change of anything seen (the surprise that makes it new)
        interrupted = bool(new_touch) or bool(np.any(changed))
        if self._glance is not None and (t >= self._glance_until or self._glance not in visual.names
                                         or interrupted):
            self._glance = None
        quiet = not nv or float(np.max(a_bot[seen_rows] * (1.0 - h[seen_rows]))) < mc.quiet
        idle = in_view & np.fromiter(map(operator.ne, names, repeat(focus_name)), bool, len(names))
        # the more familiar the watched thing was when this look at it began, the sooner the eyes
        # wander: patience x (1 - h)^boredom (a first look lasts `patience`, later ones less)
        patience = mc.patience * (1.0 - self._held_familiar) ** mc.boredom
        if mc.glance > 0.0 and self._glance is None and quiet and held > patience and idle.any():
            self._glance = names[int(np.argmax(np.where(idle, score, -np.inf)))]
            # the more familiar what it leaves, the longer it looks elsewhere (up to 4 glances)
            self._glance_until = t + mc.glance / max((1.0 - self._held_familiar) ** mc.boredom, 0.25)
        if self._glance is not None:  # a curious look: the glanced thing leads while nothing interrupts
            row = int(seen_rows[visual.names.index(self._glance)])
            extra[row] += mc.glance_pull  # curiosity's pull, part of its bottom-up: Rule 1 turns the eyes
            a_bot[row] += mc.glance_pull * gain[row]
            score[row] = max(float(np.max(score)), score[row] + mc.glance_pull * gain[row]) \
                + config.focus_hysteresis + 1e-6
        if mc.ior > 0.0:
            recent = {n: 1.0 - (t - when) / mc.ior_time for n, when in self.left_at.items()
                      if n != focus_name and t - when < mc.ior_time}  # the few things left lately
            damp = _looked_up(recent, names) if recent else np.zeros(len(names))
            score = score - mc.ior * damp
        keys = list(zip(kinds, names, parts, strict=True))
        focus = -1
        if names:
            previous_row = keys.index(self.previous) if self.previous in keys else -1
            if previous_row < 0 and focus_name in names:  # the same thing sensed another way now
                previous_row = names.index(focus_name)
            if previous_row >= 0:
                score[previous_row] += config.focus_hysteresis
            focus = int(np.argmax(score))
            if previous_row >= 0 and focus != previous_row and t - self._changed_at < mc.min_dwell:
                fresh = (t - self._contact_since.get(names[focus], -np.inf) < mc.min_dwell  # a new bout
                         and not self._own_bout.get(names[focus], False))
                interrupt = (kinds[focus] == TOUCH and fresh) or news[focus] > mc.interrupt_surprise
                if not interrupt:
                    focus = previous_row
        key = keys[focus] if focus >= 0 else None
        if key != self.previous:
            # A new fixation begins only with a new thing: the same thing seen again after a tick
            # hidden (visual, then remembered, then visual) or felt where it was seen is the look
            # going on, and restarting `min_dwell` there would hold the eyes on a flickering item.
            if key is None or focus_name != key[1]:
                self._changed_at = t
                if focus_name is not None and (key is None or key[0] != TOUCH):  # a touch draws the
                    self.left_at[focus_name] = t  # eyes without inhibiting the way back
                self._held_since = t
                self._held_familiar = self.familiar.get(key[1], 0.0) if key is not None else 0.0
        self.previous = key
        # familiarity: the focused object grows familiar, the others recover
        grow, fade = 1.0 - np.exp(-dt / mc.bore_time), np.exp(-dt / mc.recover_time)
        now = key[1] if key is not None else None
        familiar = self.familiar
        familiar.update(dict.fromkeys(filterfalse(familiar.__contains__, names), 0.0))
        watched = familiar.get(now, 0.0)
        self.familiar = dict(zip(familiar, (np.fromiter(familiar.values(), float, len(familiar)) * fade).tolist(),
                                 strict=True))
        if now is not None:
            self.familiar[now] = watched + (1.0 - watched) * grow
            self._attended_at[now] = t
        visible = np.concatenate([items.visible, np.ones(nm)])
        target = np.concatenate([items.target, recall.pos.reshape(-1, 3)])
        size = np.concatenate([items.size, recall.radius])
        return AttentionState(names, kinds, parts, labels, a_bot, a_top, target, size, focus, visible,
                              h, extra * gain)
