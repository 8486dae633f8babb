# A lease-sized check (about a minute on a started machine): the carried wheels install, envdesign_jax
# imports on the GPU image (2026-12-17: MUJOCO_GL) and one batched Hopper step runs there.
source benchmarks/device_setup.sh
python3 -c "
import time, jax, jax.numpy as jnp, envdesign_jax as E, os
t=time.time(); env=E.make('hopper'); n=16; b=E.batch_params(env,n)
reset=jax.jit(jax.vmap(env.reset_state)); step=jax.jit(jax.vmap(env.step_state))
s=reset(b, jax.random.split(jax.random.PRNGKey(0),n)); s=step(b,s,jnp.zeros((n,env.action_size)))
print('hopper step ok on', jax.devices(), 'MUJOCO_GL', os.environ.get('MUJOCO_GL'), 'obs', s.obs.shape, float(s.reward.mean()), f'{time.time()-t:.1f} s')
" 2>&1 | tee $OUT/verify.txt
