# mjil's render worker and GL probe, run by bindings/src/render.rs in a child interpreter
# (`python -I -c`, this file and then the call): `_gl_check()` alone is the probe of a GL
# backend; `main()` is a render worker.
#
# The check that a backend renders is a 16x16 frame of a sphere, in a fresh interpreter (one
# that fails half-way leaves PyOpenGL bound to its platform for the rest of the process): run
# alone as the probe of `gl_backend`, and by a render worker before its env.
#
# A render worker is a child interpreter holding one
# `gymnasium.make(id, render_mode="rgb_array")`. Own processes draw in parallel (the GIL would
# serialize threads) and keep GL out of mjil's. Protocol on stdin/stdout, little-endian u64s:
# it answers its start with GL_OK once its GL backend renders (probed by the worker itself
# when asked), then (nq, nv, nu); each request is (n, has_ctrl), then n qpos rows, n qvel rows
# and, when has_ctrl, n ctrl rows as f64; the answer is n frames of height x width x 3 bytes.
# EOF ends it.
import struct, sys, warnings

import numpy as np

def _gl_check():
    import mujoco
    m = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><light pos='0 0 3'/><geom size='1'/></worldbody></mujoco>")
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    r = mujoco.Renderer(m, 16, 16)
    r.update_scene(d)
    px = r.render()
    r.close()
    assert px.shape == (16, 16, 3) and px.max() > 0, "blank frame"

def _value(k, v):
    # mjil's option syntax back to Python values: numbers, "low,high" ranges, true/false.
    import ast
    if v.lower() in ("true", "false"):
        return k, v.lower() == "true"
    try:
        return k, ast.literal_eval(v)
    except (ValueError, SyntaxError):
        return k, v

def main():
    env_id = sys.argv[1]
    width, height, shadowsize, frame_skip, probe = map(int, sys.argv[2:7])
    kwargs = dict(_value(*a.split("=", 1)) for a in sys.argv[7:])
    out = sys.stdout.buffer
    if probe:
        # The backend's probe, when the parent has none yet: it saves a probe interpreter
        # per backend, and what fails here is GL, nothing else.
        _gl_check()
    # GL works: what fails from here on is the env or the worker, not the backend.
    out.write(struct.pack("<Q", GL_OK))
    out.flush()
    import gymnasium, mujoco
    # The parent process has loaded this model and reported its MuJoCo warnings; here they
    # would only go to MUJOCO_LOG.TXT in the user's working folder.
    mujoco.set_mju_user_warning(lambda message: None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gymnasium.make(env_id, render_mode="rgb_array", width=width, height=height,
                             **kwargs)
        env.reset(seed=0)
    u = env.unwrapped
    if shadowsize > 0:
        # Read when the GL context is made, at the first render.
        u.model.vis.quality.shadowsize = shadowsize
    nq, nv, nu = u.model.nq, u.model.nv, u.model.nu
    inp = sys.stdin.buffer
    out.write(struct.pack("<3Q", nq, nv, nu))
    out.flush()

    def read(k):
        b = inp.read(k)
        if len(b) != k:
            raise EOFError
        return b

    while True:
        try:
            n, has_ctrl = struct.unpack("<2Q", read(16))
        except EOFError:
            break
        qpos = np.frombuffer(read(8 * n * nq), "<f8").reshape(n, nq)
        qvel = np.frombuffer(read(8 * n * nv), "<f8").reshape(n, nv)
        ctrl = np.frombuffer(read(8 * n * nu), "<f8").reshape(n, nu) if has_ctrl else None
        for i in range(n):
            u.set_state(qpos[i], qvel[i])
            if ctrl is not None:
                # After mj_step MuJoCo's poses (xpos, geom_xpos, ...) are those of the last
                # substep's start, not of the new qpos: redo Gymnasium's step so the frame
                # shows exactly what env.render() shows after env.step.
                u.do_simulation(ctrl[i], frame_skip)
            out.write(np.ascontiguousarray(env.render()).tobytes())
        out.flush()
    env.close()

GL_OK = 0x6b6f5f6c67  # b"gl_ok", little-endian
