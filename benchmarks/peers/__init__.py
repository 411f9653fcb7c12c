"""The peers' own code: what a skilled user of another library would write (their env, their PPO)."""
