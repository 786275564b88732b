"""The rate limits a mission's configuration accepts (no imports: the command line checks them
while parsing, before anything heavy loads)."""

__all__ = ["BEACON_HZ_MAX", "GUIDANCE_HZ_MAX"]

#: Highest leader Guidance rate an AgentConfig accepts, Hz (rates must lie in (0, max]).
GUIDANCE_HZ_MAX = 20.0
#: Highest State beacon rate an AgentConfig accepts, Hz (rates must lie in (0, max]).
BEACON_HZ_MAX = 50.0
