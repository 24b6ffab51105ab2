import sys
from pathlib import Path

# The shared simulation helper (arm_sim.py) is imported by name; --import-mode=importlib does not
# put test directories on sys.path.
sys.path.insert(0, str(Path(__file__).parent))
