"""The `Policy` protocol: a team policy reads the world and returns one order per robot."""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    from caveswarm.sim.actions import Actions
    from caveswarm.sim.world import World


@runtime_checkable
class Policy(Protocol):
    """Scripted or learned team control. `act` sees the whole world (read only) and returns
    `Actions` for every robot (`Act.NONE` for those it leaves alone); busy robots' orders are
    ignored by the world. `finished` is True when the policy has nothing left to do."""

    name: str
    finished: bool

    def reset(self, world: World) -> None: ...

    def act(self, world: World) -> Actions: ...
