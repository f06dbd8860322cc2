"""Print the install prefixes visible to this Python that hold an ament index.

pip's isolated build environment installs the ros-jazzy-* build wheels under its own
prefix, not the target environment's, so CMake has to be told where both are.
"""

import os
import sys
import sysconfig

prefixes = []
for entry in sys.path:
    if os.path.basename(entry) != "site-packages":
        continue
    prefix = os.path.abspath(os.path.join(entry, "..", "..", ".."))
    if os.path.isdir(os.path.join(prefix, "share", "ament_index")) and prefix not in prefixes:
        prefixes.append(prefix)
for prefix in (sys.prefix, sysconfig.get_paths()["data"]):
    if os.path.isdir(os.path.join(prefix, "share", "ament_index")) and prefix not in prefixes:
        prefixes.append(prefix)
print(";".join(prefixes), end="")
