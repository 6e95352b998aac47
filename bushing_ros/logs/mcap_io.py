"""The campaign MCAP API for scripts, in one import (interfaces.md, "MCAP logs"):

    from bushing_ros.logs.mcap_io import CampaignWriter, read_campaign, write_campaign_file

Writing is `mcap_writer.py`, reading `mcap_reader.py` (over one pass of `mcap_collect.py`), the
layout both share `campaign_layout.py`; the package's own modules import from those.
"""

from .mcap_reader import read_campaign
from .mcap_writer import CampaignWriter, write_campaign_file

__all__ = ["CampaignWriter", "read_campaign", "write_campaign_file"]
