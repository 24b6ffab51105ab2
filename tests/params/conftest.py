import sys
from pathlib import Path

# helpers of this directory (fake_px4_params) import by name under --import-mode=importlib
sys.path.insert(0, str(Path(__file__).parent))
