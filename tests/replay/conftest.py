import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

# The real public logs: /work/shared/data/logs here, ../shared/data/logs relative to the repo on CI.
LOGS = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "logs"
PX4_ULOG = LOGS / "px4_sitl_quad_takeoff_loiter_rtl_v1.15dev.ulg"
AP_TLOG = LOGS / "arduplane_3.10dev_quadplane_sitl_vtol.tlog"


@pytest.fixture
def px4_ulog() -> Path:
    if not PX4_ULOG.exists():
        pytest.skip(f"real PX4 log not found at {PX4_ULOG} (shared data copy absent)")
    return PX4_ULOG


@pytest.fixture
def ardupilot_tlog() -> Path:
    if not AP_TLOG.exists():
        pytest.skip(f"real ArduPilot tlog not found at {AP_TLOG} (shared data copy absent)")
    return AP_TLOG
