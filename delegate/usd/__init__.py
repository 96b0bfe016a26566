"""Read stage: a ``Usd.Stage`` and a time code become a :class:`~delegate.snapshot.SceneSnapshot`.

The JadeTranslucent shader node is registered in Sdr on first use
(:func:`register_jade_translucent`), not at import. No GL here.
"""

from .camera import find_camera
from .framing import framing_camera
from .scene_delegate import UsdSceneDelegate
from .schema import register_jade_translucent
from .stage import open_stage

__all__ = [
           "UsdSceneDelegate",
           "find_camera",
           "framing_camera",
           "open_stage",
           "register_jade_translucent",
]
