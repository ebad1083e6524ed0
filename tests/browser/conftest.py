import sys
from pathlib import Path

# campaign_testlib (FAST_SETTINGS: the explicit nominal alpha table, no optimizer needed)
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "integration"))
