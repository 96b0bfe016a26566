"""Read stage: a ``Usd.Stage`` and a time code become a :class:`~delegate.snapshot.SceneSnapshot`.

Importing this package registers the JadeTranslucent shader node in Sdr. No GL here.
"""

from .schema import register_jade_translucent

register_jade_translucent()

from .camera import find_camera  # noqa: E402
from .framing import framing_camera  # noqa: E402
from .scene_delegate import UsdSceneDelegate  # noqa: E402
from .stage import open_stage  # noqa: E402

__all__ = ["open_stage", "UsdSceneDelegate", "find_camera", "framing_camera",
           "register_jade_translucent"]
