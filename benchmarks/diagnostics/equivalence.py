#!/usr/bin/env python
"""Equivalence harness: macmarl's ACAC against the released reference code (issue 15).

Both implementations run in one interpreter (see ``refload.py`` for the Python to use). The
reference's weights are copied onto ours, then for ``--iterations`` iterations:

1. **collection**: macmarl's runner collects first and records its uniform draws; the
   reference's runner collects with the same draws (``taps.ActionTape``). Compared: epsilon,
   per-step action probabilities of every ready agent, micro-steps executed, completed
   episodes, counted timesteps, the kept episodes step by step;
2. **batch**: the reference's kept episodes (its memory, rewards replayed in its env) go
   through ``build_batch``; compared with the batch of macmarl's own episodes and with the
   reference's squeezed tensors (observations, actions, times, masks, segment rewards);
3. **forward**: actor log-probabilities with the epsilon mixture, critic values at every
   decision point, target-critic bootstrap values; dropout off, and with the same masks;
4. **update**: one ``Learner_ACAC.train`` against one ``ActorCriticLearner.update`` on that
   batch with the same dropout masks: bootstrap values, advantages, raw and normalised
   targets, PopArt statistics, old log-probs, then per epoch critic values, each loss, each
   parameter's gradient, Adam's moments, the updated weights;
5. target syncs on both sides at the same counted episodes.

With ``--resync`` the reference's state (weights, targets, Adam moments, PopArt statistics)
is copied onto ours at every iteration, so each update is compared from equal states;
without it only at the start, and the report shows how float differences grow.
``--init-seeds`` compares freshly initialised weights (distributions and gains), and the
config table compares every hyperparameter. The JSON written to ``--out`` holds all numbers.

    taskset -c 0 /tmp/refvenv/bin/python benchmarks/diagnostics/equivalence.py --ref /tmp/acac_ref \\
        --env bp10 --seed 1 --iterations 8 --out /tmp/equivalence.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import refload  # noqa: E402

RTOL = 1e-4  # "agrees to float tolerance": max |ours - ref| <= RTOL * max |ref| + ATOL
ATOL = 1e-6


def parse() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--summarize", nargs="+", type=Path, default=None, metavar="JSON",
                    help="only print a compact summary of earlier --out files (no --ref needed)")
    ap.add_argument("--ref", help="checkout of LGAI-Research/acac")
    ap.add_argument("--ours", default=None, help="macmarl tree to test (its src/ and conf/; default: this repository), "
                                                 "e.g. a `git archive` of a commit")
    ap.add_argument("--env", default="bp10", choices=["bp6", "bp8", "bp10"])
    ap.add_argument("--seed", type=int, default=1, help="seeds both sides' initialisation and macmarl's draws")
    ap.add_argument("--iterations", type=int, default=8)
    ap.add_argument("--resync", action="store_true", help="copy the reference state onto ours every iteration")
    ap.add_argument("--max-len", type=int, default=None,
                    help="episode limit on both sides (e.g. 30: most episodes are then truncated, not terminated)")
    ap.add_argument("--start-from", type=Path, default=None,
                    help="a macmarl checkpoint (checkpoints/last.pt of the same env and config): both sides start "
                         "from its networks, PopArt statistics, Adam moments and counted episodes")
    ap.add_argument("--init-seeds", type=int, default=20, help="fresh initialisations compared (0: skip)")
    ap.add_argument("--out", type=Path, default=None, help="JSON with every measured number")
    ap.add_argument("overrides", nargs="*", help="macmarl config overrides, e.g. algo.faithful_last_target=true")
    return ap.parse_args()


# ---------------------------------------------------------------------- small helpers
class Report:
    """Rows of ``(section, quantity, max |ours - ref|, max |ref|)`` in the order computed."""

    def __init__(self):
        self.rows: list[dict] = []

    def add(self, section: str, name: str, diff: float, scale: float, note: str = "") -> None:
        ok = diff <= RTOL * scale + ATOL
        self.rows.append({"section": section, "quantity": name, "max_abs_diff": diff, "ref_scale": scale,
                          "agrees": ok, "note": note})
        flag = "" if ok else "   <-- DIFFERS"
        print(f"  [{section}] {name}: max|d|={diff:.3g} (scale {scale:.3g}){' ' + note if note else ''}{flag}",
              flush=True)

    def add_group(self, section: str, name: str, diffs: dict[str, tuple[float, float]]) -> None:
        """One row for a dict of per-tensor diffs: the worst tensor relative to its scale."""
        if not diffs:
            self.add(section, name + " (none)", 0.0, 0.0)
            return
        worst = max(diffs, key=lambda k: diffs[k][0] / (RTOL * diffs[k][1] + ATOL))
        self.add(section, f"{name} [{len(diffs)} tensors, worst {worst}]", *diffs[worst])

    def first_difference(self) -> dict | None:
        return next((r for r in self.rows if not r["agrees"]), None)


def masked(ours, ref, mask):
    from weight_map import max_diff

    return max_diff(ours[mask], ref[mask])


# ---------------------------------------------------------------------- reference pieces
def ref_views(L):
    """The reference learner's own squeezed tensors of its memory (what ``train`` builds first)."""
    batch, trace_len, _ = L.memory.sample()
    cen, dec = L._sep_joint_exps(batch)
    cen, _, cen_epi_len = L._squeeze_cen_exp(cen, len(batch), trace_len)
    dec, _, _ = L._squeeze_dec_exp(dec, len(batch), trace_len, cen[4])
    return cen, cen_epi_len, dec


def ref_episodes(memory_buf, env):
    """The reference's stored episodes as macmarl ``Episode``s; per-step team rewards come from
    replaying the recorded actions in the reference env (deterministic), which also checks that
    the replay reproduces every recorded observation, ready flag and termination."""
    import numpy as np
    from macmarl.buffer import Episode

    out = []
    for epi in memory_buf:
        T = len(epi)
        N = len(epi[0][0])
        obs = np.zeros((T + 1, N, epi[0][0][0].shape[-1]), np.float32)
        ready = np.zeros((T + 1, N), bool)
        actions = np.full((T, N), -1, np.int64)
        reward = np.zeros(T, np.float64)
        env.reset()
        for t, (o, a_st, _av, a, _r, _jr, n_o, _nav, term, mac_v, _jv, _ev) in enumerate(epi):
            obs[t] = np.stack([x.numpy()[0] for x in o])
            ready[t] = [bool(x) for x in a_st]
            sent = [int(a[i]) if ready[t, i] else -1 for i in range(N)]
            actions[t] = sent
            n_obs, r, done, info = env.step(sent)
            reward[t] = sum(r) / N
            rec = np.stack([x.numpy()[0] for x in n_o])
            if not np.array_equal(np.stack(n_obs).astype(np.float32), rec) or \
                    [bool(v) for v in info["mac_done"]] != [bool(x) for x in mac_v] or bool(done) != bool(term):
                raise RuntimeError(f"replaying a reference episode diverged at step {t}")
        obs[T] = np.stack([x.numpy()[0] for x in epi[-1][6]])
        ready[T] = [bool(x) for x in epi[-1][9]]
        term = bool(epi[-1][8])
        out.append(Episode(obs=obs, ready=ready, actions=actions, reward=reward, terminated=term,
                           truncated=not term))
    return out


class RefCapture:
    """Instrumented ``Learner_ACAC``: bootstrap values, GAE outputs, PopArt, forward outputs, steps."""

    def __init__(self, L):
        from taps import watch_step

        self.L = L
        self.reset()
        boot, gae, upd = L._get_bootstrap, L._get_gae, L.joint_critic_net.value.update

        def get_bootstrap(*a):
            out = boot(*a)
            self.boot = [t.detach().clone() for t in out]
            return out

        def get_gae(*a):
            out = gae(*a)
            self.gae = [t.detach().clone() for t in out]
            return out

        def popart_update(x):
            self.popart_in = x.detach().clone()
            out = upd(x)
            v = L.joint_critic_net.value
            self.popart_after = {"mean": v.mean.detach().clone(), "mean_sq": v.mean_sq.detach().clone(),
                                 "debias": v.debiasing_term.detach().clone(),
                                 "weight": v.weight.detach().clone(), "bias": v.bias.detach().clone()}
            return out

        L._get_bootstrap, L._get_gae, L.joint_critic_net.value.update = get_bootstrap, get_gae, popart_update
        L.joint_critic_net.register_forward_hook(lambda m, i, o: self.values.append(o[0].detach().clone()))
        for agent in L.controller.agents:
            agent.actor_net.register_forward_hook(lambda m, i, o: self.actor_out.append(o[0].detach().clone()))
        watch_step(L.joint_critic_optimizer, id, self.critic_steps)
        for agent in L.controller.agents:
            watch_step(agent.actor_optimizer, id, self.actor_steps)

    def reset(self):
        self.boot = self.gae = self.popart_in = self.popart_after = None
        for name in ("values", "actor_out", "critic_steps", "actor_steps"):  # cleared in place: watch_step holds them
            getattr(self, name).clear() if hasattr(self, name) else setattr(self, name, [])


class OursCapture:
    """Instrumented ``ActorCriticLearner`` (public attributes only)."""

    def __init__(self, learner):
        from taps import watch_step

        self.reset()
        rt, upd, norm, lp = learner.return_target, learner.critic.popart.update, learner.critic.popart.normalize, \
            learner.log_probs
        pop = learner.critic.popart

        def return_target(batch, values, cfg, gamma):
            adv, target = rt(batch, values, cfg, gamma)
            self.values_raw, self.adv, self.target = values.detach().clone(), adv.detach().clone(), target.detach().clone()
            return adv, target

        def popart_update(x):
            self.popart_in = x.detach().clone()
            out = upd(x)
            self.popart_after = {"mu_run": pop.mu_run.clone(), "nu_run": pop.nu_run.clone(), "debias": pop.debias.clone(),
                                 "weight": pop.linear.weight.detach().clone(), "bias": pop.linear.bias.detach().clone()}
            return out

        def normalize(x):
            y = norm(x)
            if self.norm_target is None:
                self.norm_target = y.detach().clone()
            return y

        def log_probs(batch, eps):
            out = lp(batch, eps)
            self.logp.append(out[0].detach().clone())
            return out

        learner.return_target, pop.update, pop.normalize, learner.log_probs = return_target, popart_update, normalize, log_probs
        learner.critic.register_forward_hook(lambda m, i, o: self.values.append(o.detach().clone()))
        names_a = {id(p): n for n, p in getattr(learner, "train_actor", learner.actor).named_parameters()}
        names_c = {id(p): n for n, p in learner.critic.named_parameters()}
        watch_step(learner.critic_opt, lambda p: names_c[id(p)], self.critic_steps)
        watch_step(learner.actor_opt, lambda p: names_a[id(p)], self.actor_steps)

    def reset(self):
        self.values_raw = self.adv = self.target = self.popart_in = self.popart_after = self.norm_target = None
        for name in ("values", "logp", "critic_steps", "actor_steps"):  # cleared in place: watch_step holds them
            getattr(self, name).clear() if hasattr(self, name) else setattr(self, name, [])


def row_maps(batch):
    """Macmarl row of each reference row for the reference's training pass (points l_0..l_{K-1}
    of each episode; macmarl's pass covers l_0..l_K)."""
    import torch

    K = batch.seg_valid.sum(1)
    starts = torch.cumsum(K + 1, 0) - (K + 1)
    idx = torch.cat([s + torch.arange(int(k)) for s, k in zip(starts.tolist(), K.tolist())])
    return {int(K.sum()): idx}


def critic_values(critic, batch, dropout: bool):
    """Normalised values ``[E, P]`` of ``critic`` on ``batch``: ``critic(prepare(batch), dropout)``, or
    ``critic(batch, prepare(batch), dropout)`` in the older interface."""
    import inspect

    prepared = critic.prepare(batch)
    if len(inspect.signature(critic.forward).parameters) == 2:
        return critic(prepared, dropout=dropout)
    return critic(batch, prepared, dropout=dropout)


def last_segment(seg_valid):
    import torch

    return seg_valid & ~torch.cat([seg_valid[:, 1:], torch.zeros_like(seg_valid[:, :1])], 1)


# ---------------------------------------------------------------------- checks
def compare_config(rargs, cfg, rep: Report) -> list[dict]:
    tc, ac = cfg.train, cfg.algo
    ref_eval = rargs.eval_freq - rargs.eval_freq % rargs.train_freq
    ours_eval = tc.eval_freq - tc.eval_freq % tc.train_freq
    pairs = [
        ("gamma", rargs.gamma, cfg.env.gamma), ("GAE lambda", rargs.GAE_lambda, ac.gae_lambda),
        ("clip ratio", rargs.clip_ratio, ac.clip_ratio), ("epochs (n_train_repeat)", rargs.n_train_repeat, ac.n_epochs),
        ("actor lr", rargs.a_lr, ac.a_lr), ("critic lr", rargs.c_lr, ac.c_lr),
        ("grad clip norm (0 = off)", rargs.grad_clip_norm, ac.grad_clip_norm),
        ("grad clip value (0 = off)", rargs.grad_clip_value, 0.0),
        ("eps start", rargs.eps_start, ac.eps_start), ("eps end", rargs.eps_end, ac.eps_end),
        ("eps stable at (episodes)", rargs.eps_stable_at, ac.eps_stable_at),
        ("target period (episodes)", rargs.c_target_update_freq, ac.c_target_update_freq),
        ("soft target update", rargs.c_target_soft_update, False),
        ("episodes per iteration", rargs.train_freq, tc.train_freq), ("env copies", rargs.n_env, tc.n_env),
        ("eval period (episodes)", ref_eval, ours_eval), ("eval episodes", rargs.eval_num_epi, tc.eval_num_epi),
        ("episode limit", rargs.env_terminate_step, cfg.env.max_len),
        ("budget (counted steps)", rargs.env_terminate_step * rargs.total_epi, cfg.total_timesteps),
        ("actor mlp", list(rargs.a_mlp_layer_size), list(ac.actor_mlp)), ("actor rnn", rargs.a_rnn_layer_size, ac.actor_rnn),
        ("critic mlp", list(rargs.c_mlp_layer_size), list(ac.critic_mlp)),
        ("critic rnn", rargs.c_rnn_layer_size, ac.critic_rnn),
        ("time emb (critic)", rargs.time_emb, ac.time_emb), ("time emb (actor)", rargs.time_emb_actor, ac.time_emb_actor),
        ("time emb dim", rargs.time_emb_dim, ac.time_emb_dim), ("time emb kind", rargs.time_emb_alg, "sinu"),
        ("actor LayerNorm", rargs.use_actor_ln, ac.use_actor_ln), ("attention", rargs.use_attention, ac.use_attention),
        ("attention heads", rargs.cc_n_head, ac.n_heads), ("value head", rargs.value_head, ac.value_head),
        ("PopArt", rargs.use_popart, ac.use_popart), ("duplicate", rargs.duplicate, ac.duplicate),
        ("shared encoder", rargs.share_encoder, False), ("obs last action", rargs.obs_last_action, False),
        ("entropy weight", rargs.etrpy_w_start, ac.ent_coef), ("critic hysteresis", rargs.critic_hys, False),
        ("advantage hysteresis", rargs.adv_hys, False),
        ("keep episodes across iterations (sample_epi; FIFO of train_freq)", rargs.sample_epi, True),
    ]
    rows = []
    for name, r, o in pairs:
        same = (float(r) == float(o)) if isinstance(r, (int, float)) and isinstance(o, (int, float)) else r == o
        rows.append({"setting": name, "reference": r, "macmarl": o, "equal": bool(same)})
        print(f"  [config] {name}: ref {r!r}  ours {o!r}{'' if same else '   <-- DIFFERS'}")
    return rows


def compare_adam(algo, learner) -> list[dict]:
    out = []
    groups = [("critic", algo.learner.joint_critic_optimizer, learner.critic_opt)] + [
        (f"actor{a.idx}", a.actor_optimizer, learner.actor_opt) for a in algo.controller.agents]
    for name, r, o in groups:
        rd, od = r.defaults, o.defaults
        row = {k: (rd.get(k), od.get(k)) for k in ("lr", "betas", "eps", "weight_decay", "amsgrad", "maximize",
                                                   "foreach", "fused")}
        out.append({"optimizer": name, **{k: list(v) for k, v in row.items()}})
        print(f"  [adam] {name}: " + ", ".join(f"{k} {v[0]!r}/{v[1]!r}" for k, v in row.items()))
    return out


def init_statistics(rargs, cfg, n_seeds: int, env, obs_batch) -> list[dict]:
    """Freshly initialised weights of both sides over ``n_seeds`` seeds: mean, std, max |w| per tensor,
    and the initial policies' spread (std of logits, mean of the largest probability) on real inputs."""
    import torch
    from acac.acac_marl.cores.acac.controller import MAC
    from acac.acac_marl.cores.acac.learner_acac import Learner_ACAC
    from macmarl.algorithms import build_learner
    from weight_map import actor_entries, critic_entries

    ref_vals: dict[str, list] = {}
    ours_vals: dict[str, list] = {}
    pol = {"ref": [], "ours": []}
    obs, time_ = obs_batch
    for s in range(n_seeds):
        torch.manual_seed(1000 + s)
        mac = MAC(env, rargs.obs_last_action, a_mlp_layer_size=rargs.a_mlp_layer_size,
                  a_rnn_layer_size=rargs.a_rnn_layer_size, c_mlp_layer_size=rargs.c_mlp_layer_size,
                  c_rnn_layer_size=rargs.c_rnn_layer_size, use_popart=rargs.use_popart, device="cpu",
                  time_emb=rargs.time_emb, time_emb_actor=rargs.time_emb_actor, init_critic=False,
                  share_encoder=rargs.share_encoder, use_attention=rargs.use_attention, cc_n_head=rargs.cc_n_head,
                  enc_n_head=rargs.enc_n_head, n_layer=rargs.n_layer, value_head=rargs.value_head,
                  time_emb_alg=rargs.time_emb_alg, time_emb_dim=rargs.time_emb_dim,
                  max_timestep=rargs.env_terminate_step, use_actor_ln=rargs.use_actor_ln, duplicate=rargs.duplicate)
        lr = Learner_ACAC(env, mac, None, rargs.gamma, c_mlp_layer_size=rargs.c_mlp_layer_size,
                          c_rnn_layer_size=rargs.c_rnn_layer_size, use_popart=rargs.use_popart)
        torch.manual_seed(2000 + s)
        ours = build_learner(cfg.algo, env.n_agent, env.obs_size[0], env.n_action[0], int(cfg.env.max_len),
                             float(cfg.env.gamma))
        for entries, module, prefix in ((actor_entries([a.actor_net for a in mac.agents]), ours.actor, "actor."),
                                        (critic_entries(lr.joint_critic_net), ours.critic, "critic.")):
            st = module.state_dict()
            for e in entries:
                if e.name.startswith("popart.") and e.name != "popart.linear.weight" and e.name != "popart.linear.bias":
                    continue
                ref_vals.setdefault(prefix + e.name, []).append(e.ours_from(e.ref).flatten())
                ours_vals.setdefault(prefix + e.name, []).append(st[e.name].flatten())
        with torch.no_grad():
            lo = ours.actor.sequence(obs, time_)  # [N, E, M, A]
            pol["ours"].append(lo)
            lref = torch.stack([a.actor_net(obs[i], eps=0.0, test_mode=True, time_emb=time_[i])[0]
                                for i, a in enumerate(mac.agents)])
            pol["ref"].append(lref)
    rows = []
    for k in ref_vals:  # noqa: PLC0206
        r, o = torch.cat(ref_vals[k]).double(), torch.cat(ours_vals[k]).double()
        row = {"tensor": k, "n": int(r.numel()), "ref_mean": float(r.mean()), "ours_mean": float(o.mean()),
               "ref_std": float(r.std()), "ours_std": float(o.std()), "ref_absmax": float(r.abs().max()),
               "ours_absmax": float(o.abs().max())}
        row["std_ratio"] = row["ours_std"] / row["ref_std"] if row["ref_std"] > 0 else float("nan")
        rows.append(row)
        print(f"  [init] {k}: std ref {row['ref_std']:.4f} ours {row['ours_std']:.4f} "
              f"(ratio {row['std_ratio']:.3f}); max|w| {row['ref_absmax']:.4f} / {row['ours_absmax']:.4f}; "
              f"mean {row['ref_mean']:+.4f} / {row['ours_mean']:+.4f}")
    for side in ("ref", "ours"):
        z = torch.cat([x.reshape(-1, x.shape[-1]) for x in pol[side]])
        logits = z - z.mean(-1, keepdim=True)
        p = torch.softmax(z, -1)
        rows.append({"tensor": f"initial policy ({side})", "logit_std": float(logits.std()),
                     "mean_max_prob": float(p.max(-1).values.mean()), "n": int(z.shape[0])})
        print(f"  [init] initial policy {side}: logit std {float(logits.std()):.4f}, "
              f"mean max prob {float(p.max(-1).values.mean()):.4f} over {z.shape[0]} inputs")
    return rows


def forward_checks(algo, learner, batch, views, eps: float, rep: Report, section: str) -> None:
    import torch
    from macmarl.networks.actor import mixed_log_probs
    from taps import DropoutTape

    L = algo.learner
    cen, _, dec = views
    jobs, jr, n_jobs, j_term, mac_v_b, j_mac_v_b, _disc, exp_valid, mac_st, jobs_seq, n_jobs_seq = cen
    seg_valid, pv = batch.seg_valid, batch.point_valid
    E, K = seg_valid.shape
    # inputs the two sides read
    ref_jobs = jobs.reshape(E, K, batch.point_obs.shape[2], -1)
    rep.add(section, "critic inputs: observations at l_0..l_{K-1}", *masked(batch.point_obs[:, :K], ref_jobs, seg_valid))
    rep.add(section, "critic inputs: start flags", *masked(batch.point_start[:, :K].float(), mac_st.float(), seg_valid))
    rep.add(section, "critic inputs: times l_k + 1", *masked(batch.point_time[:, :K].float(), jobs_seq.float(), seg_valid))
    rep.add(section, "segment rewards R_k (ref float32)", *masked(batch.seg_reward, jr[..., 0].double(), seg_valid))
    ref_term = j_term[..., 0] > 0
    rep.add(section, "terminated flag at each episode's last segment",
            *masked(batch.terminated[:, None].expand(-1, K).float(), ref_term.float(), last_segment(seg_valid)))
    with torch.no_grad():
        logits = learner.actor.sequence(batch.agent_obs, batch.agent_time)
        for e_ in sorted({0.0, eps, 0.5}):
            ours_lp = mixed_log_probs(logits, e_, batch.agent_mask)
            for i, (agent, d) in enumerate(zip(L.controller.agents, dec)):
                obs_a, act_a, _dc, ev_a, _m, seq_a, _st = d
                M = obs_a.shape[1]
                v = ev_a[..., 0] > 0
                if e_ == eps:
                    extra = batch.agent_valid[i, :, M:].any()
                    rep.add(section, f"agent {i} macro-action mask (M={M})",
                            float((batch.agent_valid[i, :, :M] != v).sum() + int(extra)), 1.0)
                    rep.add(section, f"agent {i} observations", *masked(batch.agent_obs[i, :, :M], obs_a, v))
                    rep.add(section, f"agent {i} actions", *masked(batch.agent_action[i, :, :M].float(),
                                                                   act_a[..., 0].float(), v))
                    rep.add(section, f"agent {i} start times", *masked(batch.agent_time[i, :, :M].float(),
                                                                       seq_a.float(), v))
                ref_lp = agent.actor_net(obs_a, eps=e_, time_emb=seq_a)[0]
                rep.add(section, f"agent {i} log-probs, all actions, eps={e_:.4g}", *masked(ours_lp[i, :, :M], ref_lp, v))
        nets = (L.joint_critic_net, L.joint_critic_tgt_net)
        for n in nets:
            n.eval()
        try:
            v_ref = L.joint_critic_net(jobs, mac_st, time_emb=jobs_seq)[0][..., 0]
            v_ours = critic_values(learner.critic, batch, False)[:, :K]
            rep.add(section, "critic values l_0..l_{K-1}, dropout off", *masked(v_ours, v_ref, seg_valid))
            init, boot = L._get_bootstrap(jobs, n_jobs, j_mac_v_b, mac_v_b, n_jobs_seq)
            b_ref = torch.cat([init[:, :, 0], boot[:, :, 0]], 1)
            b_ours = learner.critic.popart.denormalize(critic_values(learner.target_critic, batch, False))
            rep.add(section, "target-critic bootstrap values l_0..l_K (raw), dropout off", *masked(b_ours, b_ref, pv))
        finally:
            for n in nets:
                n.train()
        tape = DropoutTape()
        with tape.record():
            v_ref = L.joint_critic_net(jobs, mac_st, time_emb=jobs_seq)[0][..., 0]
        with tape.replay(row_maps(batch)):
            v_ours = critic_values(learner.critic, batch, True)[:, :K]
        rep.add(section, "critic values, same dropout masks", *masked(v_ours, v_ref, seg_valid))
        with tape.record():
            init, boot = L._get_bootstrap(jobs, n_jobs, j_mac_v_b, mac_v_b, n_jobs_seq)
        with tape.replay(row_maps(batch)):
            b_ours = learner.critic.popart.denormalize(critic_values(learner.target_critic, batch, True))
        b_ref = torch.cat([init[:, :, 0], boot[:, :, 0]], 1)
        rep.add(section, "target-critic bootstrap values, same dropout masks", *masked(b_ours, b_ref, pv))


def compare_step(rep: Report, section: str, who: str, entries, ref_step: dict, ours_step: dict) -> None:
    """One optimiser step of each side (``taps.watch_step`` records): gradients, Adam moments and
    step counts, weights after the step."""
    from weight_map import compare_tensors

    rep.add_group(section, f"{who} gradients", compare_tensors(entries, ours_step["grad"],
                                                               lambda t: ref_step["grad"].get(id(t))))
    for moment in ("exp_avg", "exp_avg_sq"):
        rep.add_group(section, f"{who} Adam {moment}", compare_tensors(
            entries, {k: v[moment] for k, v in ours_step["state"].items()},
            lambda t: ref_step["state"].get(id(t), {}).get(moment)))
    steps_r = sorted({float(v["step"]) for v in ref_step["state"].values()})
    steps_o = sorted({float(v["step"]) for v in ours_step["state"].values()})
    rep.add(section, f"{who} Adam step count (ref {steps_r}, ours {steps_o})", float(steps_r != steps_o), 1.0)
    rep.add_group(section, f"{who} weights after step", compare_tensors(entries, ours_step["param"],
                                                                      lambda t: ref_step["param"].get(id(t))))


def compare_update(algo, learner, rc: RefCapture, oc: OursCapture, ref_losses, ours_losses, batch, views,
                   rep: Report, section: str, n_epochs: int) -> None:
    import torch
    from weight_map import actor_entries, critic_entries, max_diff

    L = algo.learner
    seg_valid, pv = batch.seg_valid, batch.point_valid
    E, K = seg_valid.shape
    last = last_segment(seg_valid)
    term = batch.terminated[:, None].expand(-1, K)
    init, boot = rc.boot
    b_ref = torch.cat([init[:, :, 0], boot[:, :, 0]], 1)
    rep.add(section, "bootstrap values V(l_0..l_K), raw", *masked(oc.values_raw, b_ref, pv))
    adv_ref = rc.gae[0][..., 0]
    rep.add(section, "advantages, all but each episode's last segment", *masked(oc.adv, adv_ref, seg_valid & ~last))
    rep.add(section, "advantages, last segment of truncated episodes", *masked(oc.adv, adv_ref, last & ~term))
    rep.add(section, "advantages, last segment of terminated episodes", *masked(oc.adv, adv_ref, last & term))
    g_ref = torch.zeros(E, K, dtype=torch.float64)
    g_ref[seg_valid] = rc.popart_in[:, 0].double()
    g_ours = torch.zeros(E, K, dtype=torch.float64)
    g_ours[seg_valid] = oc.popart_in.double()
    rep.add(section, "raw critic targets (PopArt input), all but the last segment", *masked(g_ours, g_ref, seg_valid & ~last))
    rep.add(section, "raw critic targets, last segment", *masked(g_ours, g_ref, last),
            note="(reference: A_last alone, spec quirk 1)")
    pa, po = rc.popart_after, oc.popart_after
    for rk, ok in (("mean", "mu_run"), ("mean_sq", "nu_run"), ("debias", "debias")):
        rep.add(section, f"PopArt {ok} after update", *max_diff(po[ok].reshape(1), pa[rk].reshape(1).double()))
    rep.add(section, "PopArt-rescaled head weight", *max_diff(po["weight"], pa["weight"]))
    rep.add(section, "PopArt-rescaled head bias", *max_diff(po["bias"], pa["bias"]))
    rep.add(section, "normalised critic targets", *masked(oc.norm_target, rc.gae[1][..., 0], seg_valid))
    _, _, dec = views
    N = len(dec)
    ce = critic_entries(L.joint_critic_net)
    ae = actor_entries([a.actor_net for a in L.controller.agents])

    def gathered(out, i):
        act = dec[i][1]
        return out.gather(-1, act)[..., 0]

    for i in range(N):
        M = dec[i][0].shape[1]
        v = dec[i][3][..., 0] > 0
        rep.add(section, f"old log-probs agent {i}", *masked(oc.logp[0][i, :, :M], gathered(rc.actor_out[i], i), v))
    for ep in range(n_epochs):
        s = f"{section} epoch {ep + 1}"
        rep.add(s, "critic values (training pass)", *masked(oc.values[ep][:, :K], rc.values[ep][..., 0], seg_valid))
        rep.add(s, "critic loss", abs(ours_losses[2 * ep] - ref_losses[(1 + N) * ep]), abs(ref_losses[(1 + N) * ep]))
        compare_step(rep, s, "critic", ce, rc.critic_steps[ep], oc.critic_steps[ep])
        for i in range(N):
            M = dec[i][0].shape[1]
            v = dec[i][3][..., 0] > 0
            rep.add(s, f"log-probs agent {i}", *masked(oc.logp[ep][i, :, :M], gathered(rc.actor_out[N * (1 + ep) + i], i), v))
        a_ref = sum(ref_losses[(1 + N) * ep + 1 + i] for i in range(N))
        rep.add(s, "actor loss (sum over agents)", abs(ours_losses[2 * ep + 1] - a_ref), abs(a_ref))
        ar = {"grad": {}, "param": {}, "state": {}}
        for st in rc.actor_steps[N * ep: N * (ep + 1)]:
            for k in ar:
                ar[k].update(st[k])
        compare_step(rep, s, "actor", ae, ar, oc.actor_steps[ep])


def compare_collection(tape, step0_ours, step0_ref, got, algo, ref_eps, eps_ref, eps_ours, rep, section) -> dict:
    import numpy as np

    n_ours, n_ref = tape.ours_step - step0_ours, tape.ref_step + 1 - step0_ref
    rep.add(section, f"epsilon (ref {eps_ref:.6f})", abs(eps_ours - eps_ref), abs(eps_ref))
    rep.add(section, f"micro-steps executed per copy (ref {n_ref}, ours {n_ours})", float(abs(n_ours - n_ref)), 1.0)
    lens = algo.envs_runner.train_epi_len_new
    rep.add(section, f"completed episodes (ref {len(lens)}, ours {got.completed})", float(abs(len(lens) - got.completed)), 1.0)
    rep.add(section, f"counted timesteps (ref {int(sum(lens))}, ours {got.counted_steps})",
            float(abs(int(sum(lens)) - got.counted_steps)), 1.0)
    worst, n_cmp = 0.0, 0
    for j in range(min(n_ours, n_ref)):
        ref_p = tape.ref_probs.get(step0_ref + j)
        valid = tape.ref_valid.get(step0_ref + j)
        ours_p = tape.ours_probs.get(step0_ours + j)
        if ref_p is None or valid is None or not valid.any():
            continue
        if ours_p is None:
            worst = float("inf")
            continue
        for i, rp in enumerate(ref_p):
            rows = valid[:, i]
            if rows.any():
                worst = max(worst, float(np.abs(ours_p[i][rows] - rp[rows]).max()))
                n_cmp += int(rows.sum())
    rep.add(section, f"action probabilities of ready agents ({n_cmp} decisions)", worst, 1.0)
    ours_eps = got.episodes
    rep.add(section, f"kept episodes (ref {len(ref_eps)}, ours {len(ours_eps)})", float(abs(len(ref_eps) - len(ours_eps))), 1.0)
    bad = []
    for j, (a, b) in enumerate(zip(ours_eps, ref_eps)):
        same = (a.length == b.length and np.array_equal(a.obs, b.obs) and np.array_equal(a.ready, b.ready)
                and np.array_equal(a.actions, b.actions) and a.terminated == b.terminated)
        if not same:
            bad.append(j)
        elif np.abs(a.reward - b.reward).max() > 1e-9:
            bad.append(j)
    rep.add(section, f"kept episodes differing step by step: {bad}", float(len(bad)), 1.0)
    return {"steps": n_ours, "completed": got.completed, "counted": got.counted_steps, "differing_episodes": bad}


def compare_batches(b1, b2, rep, section) -> None:
    import dataclasses

    import torch
    from weight_map import max_diff

    worst = {}
    for f in dataclasses.fields(b1):
        x, y = getattr(b1, f.name), getattr(b2, f.name)
        if isinstance(x, torch.Tensor):
            worst[f.name] = max_diff(x.double(), y.double()) if x.shape == y.shape else (float("inf"), 0.0)
    rep.add_group(section, "batch of macmarl's episodes vs batch of the reference's", worst)


def weights_after(algo, learner, rep, section) -> None:
    from weight_map import actor_entries, compare_tensors, critic_entries

    L = algo.learner
    rep.add_group(section, "actor weights", compare_tensors(actor_entries([a.actor_net for a in L.controller.agents]),
                                                            learner.actor.state_dict(), lambda t: t))
    rep.add_group(section, "critic weights and PopArt statistics",
                  compare_tensors(critic_entries(L.joint_critic_net), learner.critic.state_dict(), lambda t: t))
    rep.add_group(section, "target critic", compare_tensors(critic_entries(L.joint_critic_tgt_net),
                                                            learner.target_critic.state_dict(), lambda t: t))


def start_from_checkpoint(algo, learner, path: Path) -> int:
    """Load a macmarl checkpoint into ours, copy it onto the reference; returns its counted episodes."""
    import torch
    from weight_map import actor_entries, adam_state_into_reference, critic_entries, store_into_reference

    data = torch.load(path, map_location="cpu", weights_only=False)
    learner.load_state_dict(data["learner"])
    L = algo.learner
    agents = L.controller.agents
    ae = actor_entries([a.actor_net for a in agents])
    store_into_reference(ae, learner.actor)
    store_into_reference(critic_entries(L.joint_critic_net), learner.critic)
    store_into_reference(critic_entries(L.joint_critic_tgt_net), learner.target_critic)
    adam_state_into_reference(ae, learner.actor, learner.actor_opt, [a.actor_optimizer for a in agents])
    adam_state_into_reference(critic_entries(L.joint_critic_net), learner.critic, learner.critic_opt,
                              [L.joint_critic_optimizer])
    return int(data["counters"]["epi_count"])


def sync_from_reference(algo, learner) -> None:
    from weight_map import actor_entries, adam_state_into, critic_entries, load_into

    L = algo.learner
    ae = actor_entries([a.actor_net for a in L.controller.agents])
    load_into(ae, learner.actor)
    load_into(critic_entries(L.joint_critic_net), learner.critic)
    load_into(critic_entries(L.joint_critic_tgt_net), learner.target_critic)
    states = {id(p): s for a in L.controller.agents for p, s in a.actor_optimizer.state.items()}
    adam_state_into(ae, states, learner.actor, learner.actor_opt)
    adam_state_into(critic_entries(L.joint_critic_net), {id(p): s for p, s in L.joint_critic_optimizer.state.items()},
                    learner.critic, learner.critic_opt)


GROUPS = ("action probabilities", "log-probs", "critic values", "bootstrap values", "advantages", "raw critic targets",
          "PopArt", "normalised critic targets", "loss", "gradients", "Adam", "weights")


def summarize(paths: list[Path]) -> list[dict]:
    """Per ``--out`` file: its arguments, the first difference, and per kind of quantity the largest
    ``max |ours - ref| / max |ref|`` over every iteration."""
    out = []
    for p in paths:
        d = json.loads(p.read_text())
        groups = {}
        for g in GROUPS:
            sel = [r for r in d["rows"] if g in r["quantity"] and r["ref_scale"] > 0]
            if sel:
                w = max(sel, key=lambda r: r["max_abs_diff"] / r["ref_scale"])
                groups[g] = {"max_rel": w["max_abs_diff"] / w["ref_scale"], "where": f"{w['section']}: {w['quantity']}"}
        first = d["first_difference"]
        out.append({"file": p.name, "args": {k: d["args"][k] for k in ("env", "seed", "iterations", "resync", "max_len",
                                                                    "start_from", "ours", "overrides") if k in d["args"]},
                    "rows": len(d["rows"]), "rows_beyond_tolerance": sum(not r["agrees"] for r in d["rows"]),
                    "first_difference": first and f"{first['section']}: {first['quantity']}",
                    "counted_steps": sum(i["counted"] for i in d["iterations"]), "worst_relative": groups})
    return out


# ---------------------------------------------------------------------- main
def main() -> None:
    args = parse()
    if args.summarize:
        print(json.dumps(summarize(args.summarize), indent=1))
        return
    if not args.ref:
        raise SystemExit("--ref is required")
    ref_root = refload.add_paths(args.ref, args.ours)
    import torch

    import acac.acac_marl.cores.acac.controller as ref_controller
    import macmarl.runner as ours_runner_module
    import macmarl_envs
    from macmarl.algorithms import build_learner
    from macmarl.buffer import build_batch
    from macmarl.networks.time_embedding import SinusoidalTimeEmbedding
    from macmarl.runner import Runner
    from macmarl.train import compose_config
    from macmarl.trainer import linear_schedule
    from taps import ActionTape, BackwardTape, DropoutTape
    from weight_map import actor_entries, coverage, critic_entries, load_into, max_diff

    torch.set_num_threads(1)
    t0 = time.perf_counter()
    rep = Report()
    limit = [f"env.max_len={args.max_len}"] if args.max_len else []
    cfg = compose_config([f"env={args.env}", f"seed={args.seed}", *limit, *args.overrides])
    ac, tc = cfg.algo, cfg.train
    import macmarl

    print(f"reference: {ref_root}; macmarl: {Path(macmarl.__file__).parents[2]}; overrides: {args.overrides or 'none'}")
    ref_set = {"env_terminate_step": args.max_len} if args.max_len else {}
    algo, rargs = refload.build_reference(ref_root, args.env, args.seed, **ref_set)
    L = algo.learner
    env = algo.env
    N, D, A = env.n_agent, env.obs_size[0], env.n_action[0]
    try:
        print("== configuration")
        config_rows = compare_config(rargs, cfg, rep)
        torch.manual_seed(args.seed)
        learner = build_learner(ac, N, D, A, int(cfg.env.max_len), float(cfg.env.gamma))
        print("== optimisers")
        adam_rows = compare_adam(algo, learner)
        ae = actor_entries([a.actor_net for a in L.controller.agents])
        ce = critic_entries(L.joint_critic_net)
        problems = coverage(ae, L.controller.agents[0].actor_net, learner.actor) + \
            coverage(ce, L.joint_critic_net, learner.critic)
        for p in problems:
            print("  [mapping] " + p)
        if problems:
            raise SystemExit("parameter mapping incomplete")
        te = SinusoidalTimeEmbedding(int(cfg.env.max_len), int(ac.time_emb_dim)).table
        rep.add("setup", "sinusoidal time table (actor)", *max_diff(te, L.controller.agents[0].actor_net.time_embedding.weight))
        rep.add("setup", "sinusoidal time table (critic)", *max_diff(te, L.joint_critic_net.time_embedding.weight))
        load_into(ae, learner.actor)
        load_into(ce, learner.critic)
        load_into(critic_entries(L.joint_critic_tgt_net), learner.target_critic)
        gamma = float(cfg.env.gamma)

        core = macmarl_envs.make_vec(cfg.env.name, num_envs=int(tc.n_env), max_cycles=int(cfg.env.max_len),
                                     **dict(cfg.env.kwargs))
        core.reset(seed=args.seed)
        tape = ActionTape(args.seed)
        tape.wrap_core(core)
        tape.patch_reference(algo.controller, ref_controller)
        runner = Runner(core, learner.actor, tape.rng(), gamma, "faithful")
        tape.wrap_runner(runner, ours_runner_module)
        rc, oc = RefCapture(L), OursCapture(learner)
        btape, dtape = BackwardTape(), DropoutTape()
        epi_ref = epi_ours = 0
        if args.start_from:
            epi_ref = epi_ours = start_from_checkpoint(algo, learner, args.start_from)
            print(f"started from {args.start_from} at {epi_ref} counted episodes")
            weights_after(algo, learner, rep, "start")
        iterations = []
        init_rows = []
        for it in range(args.iterations):
            sec = f"it{it + 1}"
            print(f"== iteration {it + 1}")
            if args.resync and it > 0:
                sync_from_reference(algo, learner)
            eps_ref = algo.eps_call.get_value(epi_ref)
            eps_ours = linear_schedule(epi_ours, ac.eps_start, ac.eps_end, ac.eps_stable_at)
            s_ours, s_ref = tape.ours_step, tape.ref_step + 1
            got = runner.collect(int(tc.train_freq), eps_ours)
            algo.envs_runner.train_epi_len_new = []
            algo.envs_runner.run(eps=eps_ref, n_epis=rargs.train_freq)
            ref_eps = ref_episodes(list(L.memory.buf), env)
            coll = compare_collection(tape, s_ours, s_ref, got, algo, ref_eps, eps_ref, eps_ours, rep, sec + " collect")
            batch = build_batch(ref_eps, gamma)
            compare_batches(build_batch(got.episodes, gamma), batch, rep, sec + " batch")
            views = ref_views(L)
            forward_checks(algo, learner, batch, views, eps_ours, rep, sec + " forward")
            if it == 0 and args.init_seeds:
                print("== initialisation statistics")
                init_rows = init_statistics(rargs, cfg, args.init_seeds, env,
                                            (batch.agent_obs, batch.agent_time))
            rc.reset()
            oc.reset()
            with dtape.record(), btape.record():
                L.train(eps_ref, algo.c_hys_call.get_value(epi_ref), algo.adv_hys_call.get_value(epi_ref),
                        algo.etrpy_w_call.get_value(epi_ref), algo.critic_hys, algo.adv_hys)
            ref_losses = list(btape.losses)
            with dtape.replay(row_maps(batch)), btape.record():
                stats = learner.update(batch, eps_ours)
            ours_losses = list(btape.losses)
            compare_update(algo, learner, rc, oc, ref_losses, ours_losses, batch, views, rep, sec + " update",
                           int(ac.n_epochs))
            if not rargs.sample_epi:
                L.memory.buf.clear()
            epi_ref += rargs.train_freq
            epi_ours += int(tc.train_freq)
            synced = []
            if epi_ref % rargs.c_target_update_freq == 0:
                L.update_critic_target_net()
                L.update_actor_target_net()
                synced.append("ref")
            if epi_ours % int(ac.c_target_update_freq) == 0:
                learner.sync_target()
                synced.append("ours")
            weights_after(algo, learner, rep, sec + " after")
            iterations.append({"iteration": it + 1, "eps": eps_ref, **coll, "target_synced": synced,
                               "ours_stats": stats, "ref_losses": ref_losses, "ours_losses": ours_losses})
        first = rep.first_difference()
        print("== result")
        print(f"first quantity beyond tolerance (rtol {RTOL}, atol {ATOL}): "
              f"{first['section'] + ': ' + first['quantity'] if first else 'none'}")
        if args.out:
            args.out.write_text(json.dumps({
                "args": {k: str(v) for k, v in vars(args).items()}, "rtol": RTOL, "atol": ATOL,
                "config": config_rows, "adam": adam_rows, "init": init_rows, "rows": rep.rows,
                "iterations": iterations, "first_difference": first, "wall_s": time.perf_counter() - t0,
            }, indent=1, default=str))
            print(f"wrote {args.out}")
    finally:
        algo.envs_runner.close()


if __name__ == "__main__":
    main()
