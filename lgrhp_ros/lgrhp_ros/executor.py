"""A lean single-node executor for the 500 Hz simulator <-> controller loop.

rclpy's executors build a new rcl wait set, a handler coroutine and a task for every callback
they run. At the 500 state and 500 command messages per second of the synchronized loop that
bookkeeping was about half of the controller's and 40% of the simulator's time (measured with
py-spy). :class:`LeanExecutor` keeps one rcl wait set for the node's subscriptions, timers,
guard conditions and waitables (QoS event handlers), re-adds the entities before each wait (as
rcl requires) and calls the callbacks directly, in the order timers, subscriptions (up to
``MAX_TAKEN`` queued messages each per wake-up; a batching executor up to each queue's depth),
guard conditions, waitables. It rebuilds the
wait set when the node's entities change (e.g. a timer created in a callback). It has no
callback groups, services or clients: a node with services or clients is refused. SIGINT /
SIGTERM wake it through rclpy's signal guard condition and end ``spin`` with
:class:`rclpy.executors.ExternalShutdownException`, as ``rclpy.spin`` does.

``batch_period_s`` > 0 (the nodes that only listen: recorder, scene, terrain node): after each
wake-up the executor sleeps that long, so that it wakes at most 1 / batch_period_s times a second
and takes what came meanwhile from the subscriptions' queues (their QoS depth must hold a
period's messages), as many as each queue holds, so that a faster graph cannot outrun it (with
``MAX_TAKEN`` per wake-up the recorder took at most ~1300 messages a second of each topic and
lost messages of the 500 Hz topics once the graph ran at 2.5 times real time); when it stops it
takes what is still queued. Each wake-up costs a wait set
round trip through the middleware, about as much as a message's callback, and a node that
answers nobody need not wake for every one of the 1000 messages a second of the 500 Hz loop.
Its timers run up to one period late.

It uses rclpy's own binding layer (``rclpy_implementation``), as rclpy's executors do; the
rclpy version is pinned in the lock file.
"""
from __future__ import annotations

import time

_MESSAGE_ONLY = None  # rclpy's Subscription.CallbackType.MessageOnly, set on first use

#: at most this many messages of one subscription are taken per wake-up
MAX_TAKEN = 20

#: a batching executor's messages per wake-up from a keep-all subscription (no depth to go by)
BATCH_KEEP_ALL_TAKEN = 10_000

#: how long one wait may block before the shutdown flag is looked at again [s]
WAIT_TIMEOUT_S = 0.1

#: the signal guard conditions of the executors that stopped, kept alive (see LeanExecutor.spin)
_SIGNAL_GUARDS: list = []


def lean_node_options() -> dict:
    """Keyword arguments for a node the lean executor spins: no parameter services (it serves
    none; parameters are set at start-up with ``--ros-args -p``) and no type-description
    service, whose waitables would cost every wake-up."""
    from rclpy.parameter import Parameter

    return {"start_parameter_services": False,
            "parameter_overrides": [Parameter("start_type_description_service", value=False)]}


class LeanExecutor:
    """Spins one rclpy node (subscriptions, timers, guard conditions, waitables)."""

    def __init__(self, node, batch_period_s: float = 0.0) -> None:
        global _MESSAGE_ONLY
        from rclpy.executors import ExternalShutdownException
        from rclpy.impl.implementation_singleton import rclpy_implementation
        from rclpy.signals import SignalHandlerGuardCondition
        from rclpy.subscription import Subscription

        services, clients = list(node.services), list(node.clients)
        if services or clients:
            raise ValueError(f"LeanExecutor spins no services or clients (node '{node.get_name()}' has "
                             f"{len(services)} services, {len(clients)} clients)")
        self._rclpy = rclpy_implementation
        self._shutdown_exception = ExternalShutdownException
        _MESSAGE_ONLY = Subscription.CallbackType.MessageOnly
        self.node = node
        self.context = node.context
        self._sigint_gc = SignalHandlerGuardCondition(self.context)
        self._signature = None
        self._subs, self._sub_handles = (), []  # set by _build
        self.batch_period_s = float(batch_period_s)

    def _entities(self) -> tuple:
        n = self.node
        return (tuple(n.subscriptions), tuple(n.timers), tuple(n.guards), tuple(n.waitables))

    def _build(self, entities: tuple) -> None:
        from rclpy.waitable import NumberOfEntities

        subs, timers, guards, waitables = entities
        count = NumberOfEntities(len(subs), len(guards) + 1, len(timers), 0, 0)
        for w in waitables:
            count += w.get_num_entities()
        self._wait_set = self._rclpy.WaitSet(count.num_subscriptions, count.num_guard_conditions, count.num_timers,
                                             count.num_clients, count.num_services, count.num_events,
                                             self.context.handle)
        self._subs, self._timers, self._guards, self._waitables = entities
        self._signature = tuple(len(e) for e in entities)
        # handles looked up once (each .handle is a property call)
        self._sub_handles = [sub.handle for sub in subs]
        self._timer_handles = [tmr.handle for tmr in timers]
        self._guard_handles = [gc.handle for gc in guards] + [self._sigint_gc.handle]
        # per subscription: its handle and how many of its messages one wake-up takes
        self._subs_by_pointer = {h.pointer: (h, sub, self._take_limit(sub)) for h, sub in zip(self._sub_handles, subs)}

    def _take_limit(self, sub) -> int:
        """Messages of ``sub`` taken per wake-up: ``MAX_TAKEN``, or for a batching executor all
        its queue can hold (its QoS depth; a keep-all queue ``BATCH_KEEP_ALL_TAKEN``)."""
        if self.batch_period_s <= 0:
            return MAX_TAKEN
        depth = int(sub.qos_profile.depth)
        return max(depth, MAX_TAKEN) if depth > 0 else BATCH_KEEP_ALL_TAKEN

    def spin_once(self, timeout_s: float = WAIT_TIMEOUT_S) -> None:
        """Wait up to ``timeout_s`` for work and run every callback that is ready."""
        entities = self._entities()
        if self._signature is None or tuple(len(e) for e in entities) != self._signature \
                or entities[:2] != (self._subs, self._timers):
            self._build(entities)
        ws = self._wait_set
        ws.clear_entities()
        for h in self._sub_handles:
            ws.add_subscription(h)
        for h in self._timer_handles:
            ws.add_timer(h)
        for h in self._guard_handles:
            ws.add_guard_condition(h)
        for w in self._waitables:
            w.add_to_wait_set(ws)
        ws.wait(int(timeout_s * 1e9))
        if not self.context.ok():
            raise self._shutdown_exception()
        ready_timers = ws.get_ready_entities("timer")
        ready_subs = ws.get_ready_entities("subscription")
        ready_guards = ws.get_ready_entities("guard_condition")
        ready_waitables = [w for w in self._waitables if w.is_ready(ws)] if self._waitables else ()
        if ready_timers:
            for tmr in self._timers:
                # a cancelled timer can still be reported ready by rcl: ask the timer itself
                if tmr.handle.pointer in ready_timers and tmr.handle.is_timer_ready():
                    tmr.handle.call_timer()
                    tmr.callback()
        for pointer in ready_subs:
            # a bounded number of queued messages: a busy subscriber needs fewer waits, and its
            # timers still run when messages come faster than it takes them
            self._take(*self._subs_by_pointer[pointer])
        if ready_guards:
            for gc in self._guards:
                if gc.handle.pointer in ready_guards and gc.callback is not None:
                    gc.callback()
        for w in ready_waitables:
            _run(w.execute(w.take_data()))

    @staticmethod
    def _take(handle, sub, limit: int | None) -> None:
        """Run ``sub``'s callback on up to ``limit`` of its queued messages (None: all)."""
        message_only = sub._callback_type is _MESSAGE_ONLY
        taken_count = 0
        while limit is None or taken_count < limit:
            taken = handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                break
            sub.callback(taken[0]) if message_only else sub.callback(*taken)
            taken_count += 1

    def _drain(self) -> None:
        """Take and handle every message still queued (a batching node stopped while it slept:
        what came in its last period is not lost)."""
        for handle, sub in zip(self._sub_handles, self._subs):
            try:
                self._take(handle, sub, None)
            except Exception:  # noqa: BLE001 - the node is being stopped: what cannot be taken is gone
                continue

    def spin(self) -> None:
        """Run callbacks until the context shuts down (or a callback raises)."""
        try:
            while self.context.ok():
                self.spin_once()
                if self.batch_period_s > 0:
                    time.sleep(self.batch_period_s)
        finally:
            if self.batch_period_s > 0:
                self._drain()
            # the wait set holds raw pointers to the node's entities: it goes first, now, rather
            # than whenever the garbage collector gets to it (possibly after the node's entities
            # or the context are gone: a segmentation fault in whatever Python code runs then)
            wait_set = getattr(self, "_wait_set", None)
            self._wait_set, self._sub_handles, self._timer_handles, self._guard_handles = None, [], [], []
            self._subs_by_pointer, self._signature = {}, None
            if wait_set is not None:
                wait_set.destroy_when_not_in_use()
            # the signal guard condition is not destroyed: rclpy's signal thread triggers the guard
            # conditions registered with it, and one destroyed under it (a KeyboardInterrupt ends the
            # spin before that thread is done) segfaulted in rcl_trigger_guard_condition (a core of the
            # recorder). It lives until the process ends.
            _SIGNAL_GUARDS.append(self._sigint_gc)


def _run(coroutine) -> None:
    """Run a waitable's ``execute`` coroutine to its end (they do not await anything)."""
    try:
        while True:
            coroutine.send(None)
    except StopIteration:
        pass
