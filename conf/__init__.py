"""The training app's Hydra configs, as the package ``macmarl.conf`` (``pkg://macmarl.conf``).

They live at the top of the repository, in ``conf/``; ``src/macmarl/conf`` is a symbolic link to
this folder, so the same files are the package in a checkout, an editable install and a wheel
(where setuptools copies them in). Add a config folder of your own with ``hydra.searchpath``
(README, "Configuration").
"""
