"""Many questions at once, kept: the atlas over a grid of settings (:mod:`.atlas`), the
engine that cuts it into chunks, resumes and reports progress (:mod:`.engine`) and the
store that keeps each chunk (:mod:`.store`).

``pamjoint.atlas`` is the function :func:`pamjoint.atlas.atlas.atlas` (the name users
call); import this layer's modules by their full names, ``from pamjoint.atlas.store
import ...``. See ``docs/architecture.md``.
"""
