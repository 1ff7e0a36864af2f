"""``feeddrive view``: a finished run replayed in 3D in the browser (docs/browser.md).

:mod:`.replay` holds the playback rules and the poses (plain numpy), :mod:`.studio` serves
them through MuJoCo Studio's web viewer, which the mujoco wheel brings.
"""
