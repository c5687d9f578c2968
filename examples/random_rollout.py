"""Minimal Glovebox-v0 rollout: random operator input, headless, prints what the env reports."""

import gymnasium as gym

import glovebox_env  # noqa: F401  (registers Glovebox-v0)

env = gym.make("Glovebox-v0")
observation, info = env.reset(seed=0)
for step in range(300):
    observation, reward, terminated, truncated, info = env.step(env.action_space.sample())
    if step % 100 == 0:
        print(
            f"t={info['time_s']:5.2f} s  TCP={observation['ee_pose'][:3].round(3)}  "
            f"clutches={info['clutch_count']}  unsafe contacts={info['unsafe_contact_count']}  reward={reward}"
        )
env.close()
