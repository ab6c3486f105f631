"""Learning: BC, SAC, BC+SAC, CL-SAC (the paper's method), AWAC and PPO on dexlab grasping tasks.

Import ``worker.learn.config`` without torch; everything else imports torch lazily per module.
"""
