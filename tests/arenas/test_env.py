import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from lifelong.arenas import EPuckEnv, EPuckVectorEnv, builtin_arena_names, save_png
from lifelong.arenas.registry import registered_ids


@pytest.mark.parametrize("env_id", registered_ids())
def test_check_env(env_id):
    check_env(gym.make(env_id).unwrapped, skip_render_check=True)


@pytest.mark.parametrize("arena", builtin_arena_names())
def test_every_arena_renders(arena, tmp_path):
    env = EPuckEnv(arena, render_mode="rgb_array")
    env.reset(seed=0)
    forward = np.array([1.0, 0.0], np.float32) if env.world.robot.continuous else 1
    for _ in range(20):
        env.step(forward)
    img = env.render()
    side = int(round(env.spec_arena.size[0] * 200)) + 1  # 200 pixels a metre
    assert img.shape == (side, side, 3) and img.dtype == np.uint8
    path = save_png(env.spec_arena, tmp_path / f"{arena}.png", env.world.trajectories[0])
    assert path.stat().st_size > 0


def test_vector_env_matches_single_envs():
    n, steps = 6, 300
    actions = np.random.default_rng(2).choice(3, (steps, n), p=[0.2, 0.6, 0.2])
    vec = EPuckVectorEnv(n, "Test_Arena_4")
    obs, _ = vec.reset(seed=10)
    vec_obs = [obs]
    for a in actions:
        vec_obs.append(vec.step(a)[0])
    for i in range(n):
        single = EPuckEnv("Test_Arena_4")
        o, _ = single.reset(seed=10 + i)
        assert (o == vec_obs[0][i]).all()
        for t, a in enumerate(actions[:, i]):
            o = single.step(int(a))[0]
            assert (o == vec_obs[t + 1][i]).all(), f"robot {i} differs at step {t}"


def test_vector_env_truncates_and_resets():
    vec = EPuckVectorEnv(3, "Training_Arena_1", max_episode_steps=5)
    vec.reset(seed=0)
    for _ in range(4):
        assert not vec.step(np.ones(3, dtype=int))[3].any()
    _, _, _, truncated, infos = vec.step(np.ones(3, dtype=int))
    assert truncated.all() and infos["_final_obs"].all() and infos["_final_info"].all()
    assert all(o.shape == vec.single_observation_space.shape for o in infos["final_obs"])


def test_vector_env_infos_follow_gymnasiums_same_step_convention():
    """Robots that truncate at different steps: the masks name exactly them, as gymnasium's SyncVectorEnv does."""
    import gymnasium as gym

    ours = EPuckVectorEnv(2, "Training_Arena_1", max_episode_steps=3)
    ours.reset(seed=0)
    ours._steps[1] = 1  # robot 1 is one step ahead: it truncates alone, on the second step
    ours.step(np.ones(2, dtype=int))
    _, _, _, truncated, infos = ours.step(np.ones(2, dtype=int))
    assert truncated.tolist() == [False, True] and infos["_final_obs"].tolist() == [False, True]
    assert infos["final_obs"][0] is None and infos["final_obs"][1] is not None
    sync = gym.vector.SyncVectorEnv([lambda: gym.make("lifelong/Training_Arena_1-v0", max_episode_steps=1)] * 2,
                                    autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)
    sync.reset(seed=0)
    _, _, _, _, theirs = sync.step(np.ones(2, dtype=int))
    assert {"final_obs", "_final_obs", "final_info", "_final_info"} <= set(theirs)


def test_world_state_restores_the_future():
    """get_state/set_state: what checkpoints use so that a resumed run continues the same world."""
    vec = EPuckVectorEnv(4, "Test_Arena_4")  # blue robots steer with their robots' RNGs
    vec.reset(seed=5)
    actions = np.random.default_rng(0).choice(3, (400, 4))
    for a in actions[:100]:
        vec.step(a)
    saved = vec.world.get_state()
    first = [vec.step(a)[0] for a in actions[100:]]
    vec.world.set_state(saved)
    again = [vec.step(a)[0] for a in actions[100:]]
    np.testing.assert_array_equal(np.array(first), np.array(again))
    with pytest.raises(ValueError, match="cannot restore"):
        EPuckVectorEnv(3, "Test_Arena_4").world.set_state(saved)
