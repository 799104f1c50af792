"""The plant: the MJCF contract and the MuJoCo feed drive (feed_drive), what the controller measures
(sensors) and how its command becomes a current (drive, with their noise and profiles), the factors a
sweep varies (factors), the shipped model files (model_files) and MJCF edits (model_edit).

Imports control/ and MuJoCo; nothing above it (the reference, the loop, the recorders)."""
