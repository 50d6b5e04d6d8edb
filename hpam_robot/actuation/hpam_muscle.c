/* The h-PAM muscle as a MuJoCo engine plugin with the actuator capability ("hpam.muscle").
 *
 * Built by setuptools with the package (setup.py) and loaded by hpam_robot.actuation.plugin
 * from the package's own folder; it registers itself from mjPLUGIN_LIB_INIT when loaded.
 *
 * One plugin instance drives the muscles of one robot. Its actuators, in actuator order, are
 *   - a muscle: an actuator on a tendon (the muscle's tendon between its lids). Its control is
 *     the commanded pressure (kPa); with dyntype="filterexact" (dynprm[0] = the valve's time
 *     constant tau, s) its activation is the chamber pressure p (kPa), integrated by MuJoCo:
 *     dp/dt = (p_cmd - p) / tau; with dyntype="none" the valve is ideal and p = the control.
 *     actearly="true" makes the force use the pressure at the end of the step (as the numpy
 *     MuscleBank does). The force along the tendon is curve 0 (-F, N: a muscle pulls).
 *   - optionally, after each muscle, joint actuators: that muscle's wall pads. Each is a position
 *     servo of stiffness pad_gain (N/m) towards curve 1 (the pad target, m) of its muscle:
 *     force = pad_gain * target + (0 + (-pad_gain) * length + 0 * velocity), the arithmetic of
 *     MuJoCo's native position actuator that the numpy bank drives.
 *
 *   - with the gas model (config attribute "gas"), a muscle has dyntype="user" and actdim 1:
 *     its activation is the chamber pressure p (kPa, gauge) and this plugin computes its rate
 *     dp/dt (actuator_act_dot) from the ISO 6358 valve flow into the muscle's volume (the
 *     arithmetic of hpam_robot.actuation.chamber.ChamberModel, layout below); MuJoCo's Euler
 *     step p + dt dp/dt integrates it. Its control is the regulator setpoint (kPa) or the valve
 *     opening in [-1, 1].
 *
 *   - implicit stiffness (config attribute "implicit" = alpha > 0, with the gas model): a muscle
 *     has actdim 2 and gaintype affine with gainprm = [0, 0, -1]. Its second activation is a
 *     damping coefficient D = alpha dt K (N s/m), K = -(dF/dL + dF/dp dp/dL) the muscle's local
 *     stiffness along its tendon (the curve's slope at (L, p) plus the trapped gas's spring,
 *     dp/dL at fixed gas mass), set each step through act_dot so that the next activation (the
 *     one MuJoCo's implicit integrators read, actearly) is D. The plugin adds -D v to the force
 *     (v the tendon velocity at the start of the step) and MuJoCo's implicit, implicitfast or
 *     discrete integrator, through mjd_actuator_vel (gain_vel * next act = -D), solves the
 *     damping at the end-of-step velocity (the discrete one also in its constraint solve;
 *     implicitfast solves the constraints without it): the force becomes F(L, p) - D v_next,
 *     the linearised F(L + alpha dt v_next, ...), the linearly implicit Euler step of the
 *     muscle's stiffness (alpha 1: backward Euler; alpha >= 1/2: unconditionally stable for a
 *     linear spring). D vanishes with dt, so the converged result is unchanged. Under any
 *     other integrator (whose step ignores velocity derivatives) D is 0: explicit, as without
 *     the attribute.
 *
 * Config attributes of an instance:
 *   curves     name of the <custom><numeric> field that holds the resampled curves (below)
 *   pad_gain   pad servo stiffness (N/m), needed when the instance has pad actuators
 *   gas        name of the <custom><numeric> field of the gas model (optional)
 *   implicit   alpha in (0, 4], the implicit stiffness factor (optional, needs gas)
 *
 * Layout of both fields (all mjtNum): a header, declared once in hpam_robot/actuation/layout.py
 * (generated into hpam_layout.h: the named offsets HPAM_CURVES_* and HPAM_GAS_* and the rule of
 * every header value), then node data:
 *   curves: [HPAM_CURVES_HEADER ...] node values V[iy][ix][f], iy in [0, n_p], ix in [0, n_e],
 *           f in [0, nf) (nf 1: force; 2: force and pad target)
 *   gas:    [HPAM_GAS_HEADER ...] volume cells C[iy][ix][k] (m^3), k = 0..3 (c0..c3), on the
 *           curves' grid (padding cells past the last node have c1, c2, c3 = 0)
 * The lookup is exactly MuscleCurves/MuscleBank's: x = clip(a1 L + a0, x_lo, x_hi) (L the
 * tendon length, m), y = clip(p inv_dp, 0, n_p), cell (ix, iy) = (int) (x, y), fx = x - ix,
 * fy = y - iy, value = ((c0 + fx c1) + fy c2) + (fx fy) c3 with c0 = V00, c1 = V01 - V00,
 * c2 = V10 - V00, c3 = ((V11 - V10) - V01) + V00 (c1, c2, c3 = 0 past the last node).
 */

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>
#include <mujoco/mjplugin.h>

/* offsets and validity rules of both headers, generated from hpam_robot/actuation/layout.py */
#include "hpam_layout.h"

/* Safety (any model, any later write to it):
 *   - at init every header value is checked against its rule (hpam_layout.h, one table per
 *     block), the field sizes are computed in size_t with overflow checks and must match, the
 *     node values must be finite, and the actuators' addresses must lie in their arrays;
 *   - the validated headers, with the field's address and size, are kept in the instance. Every
 *     callback compares them with the model it is given (a memcmp of the headers: the model's
 *     numeric_data may have been written since init, or be a Batch simulation's expanded copy).
 *     A changed header is validated again (header rules and sizes; the nodes are read where
 *     they lie, so a change of node values alone, e.g. a stronger world in a Batch, takes
 *     effect); an invalid one is never read: the instance's forces are NaN (MuJoCo then warns
 *     mjWARN_BADQACC and resets the data) with one mju_warning.
 *   - a bad control (NaN, inf or |u| > mjMAXVAL) makes MuJoCo treat all controls as 0 for the
 *     step (and warn mjWARN_BADCTRL) without changing d->ctrl; the plugin reads d->ctrl, so it
 *     does the same. A non-finite (or huge) pressure activation gives a NaN force, as MuJoCo's
 *     own actuators give for a NaN activation: MuJoCo warns and resets, the muscle recovers.
 */

typedef struct {
  int numeric;     /* id of the curves field */
  double pad_gain; /* N/m */
  int gas;         /* id of the gas field, -1 without the gas model */
  /* the validated headers and where their fields lie (see Safety above) */
  mjtNum ch[HPAM_CURVES_HEADER];
  mjtNum gh[HPAM_GAS_HEADER];
  mjtSize cadr, csize, gadr, gsize;
  int warned;      /* the invalid-data warning was given */
  /* 1 - exp(-dt / tau) of the last (dt, tau) seen: MuJoCo's filterexact expression, computed
     once instead of every step (again whenever dt or tau changes) */
  double dt, tau, keep;
  double alpha;    /* implicit stiffness factor; 0: off */
} hpam_instance;

static const char* const hpam_attributes[] = {"curves", "pad_gain", "gas", "implicit"};

/* a * b in size_t; 0 on overflow */
static int hpam_mul(size_t a, size_t b, size_t* out) {
  if (a && b > SIZE_MAX / a) return 0;
  *out = a * b;
  return 1;
}

/* header + (n_p + 1) (n_e + 1) per_node, or 0 on overflow (n_p, n_e already validated) */
static size_t hpam_expected(size_t header, double n_p, double n_e, double per_node) {
  size_t a, b;
  if (!hpam_mul((size_t)n_p + 1, (size_t)n_e + 1, &a) || !hpam_mul(a, (size_t)per_node, &b) ||
      b > SIZE_MAX - header) {
    return 0;
  }
  return header + b;
}

/* the header h against its rules (and, for the gas block, the curves header c); the offset
   of the first broken rule, or -1. why: the rule's effective range, for the message */
static int hpam_check_rules(const mjtNum* h, const hpam_rule* rules, int n, const mjtNum* c,
                            char* why, size_t len) {
  for (int k = 0; k < n; k++) {
    const hpam_rule* r = rules + k;
    double v = h[k], lo = r->lo, hi = r->hi;
    if (r->lo_ref >= 0 && h[r->lo_ref] > lo) lo = h[r->lo_ref];
    if (r->hi_ref >= 0 && h[r->hi_ref] < hi) hi = h[r->hi_ref];
    int ok = isfinite(v) && ((r->flags & HPAM_RULE_LO_OPEN) ? v > lo : v >= lo) &&
             ((r->flags & HPAM_RULE_HI_OPEN) ? v < hi : v <= hi) &&
             (!(r->flags & HPAM_RULE_INTEGER) || v == floor(v));
    if (ok && r->same_as >= 0 && c && !(v == c[r->same_as])) {
      snprintf(why, len, "%s = %.17g must equal the curves' %s = %.17g", r->name, v,
               hpam_curves_rules[r->same_as].name, c[r->same_as]);
      return k;
    }
    if (!ok) {
      snprintf(why, len, "%s = %.17g must be %s in %c%.17g, %.17g%c", r->name, v,
               (r->flags & HPAM_RULE_INTEGER) ? "an integer" : "finite",
               (r->flags & HPAM_RULE_LO_OPEN) ? '(' : '[', lo, hi,
               (r->flags & HPAM_RULE_HI_OPEN) ? ')' : ']');
      return k;
    }
  }
  return -1;
}

/* the field id of m: its header pointer, address and size if it lies inside numeric_data */
static const mjtNum* hpam_field(const mjModel* m, int id, mjtSize* adr, mjtSize* size) {
  if (id < 0 || id >= m->nnumeric) return NULL;
  mjtSize a = m->numeric_adr[id], n = m->numeric_size[id];
  if (a < 0 || n < 0 || a > m->nnumericdata || n > m->nnumericdata - a) return NULL;
  *adr = a;
  *size = n;
  return m->numeric_data + a;
}

/* validate field id of m as a block (rules, size); nodes: also check that the node values are
   finite. Copies the header to hcopy; 0, or -1 with the reason in why */
static int hpam_validate(const mjModel* m, int id, int gas, const mjtNum* curves, int nodes,
                         mjtNum* hcopy, mjtSize* adr, mjtSize* size, char* why, size_t len) {
  const int nh = gas ? HPAM_GAS_HEADER : HPAM_CURVES_HEADER;
  const char* kind = gas ? "gas" : "curve";
  const mjtNum* h = hpam_field(m, id, adr, size);
  if (!h) {
    snprintf(why, len, "lies outside the model's numeric data");
    return -1;
  }
  if (*size < nh || h[0] != 1.0) {
    snprintf(why, len, "is not a version-1 %s field", kind);
    return -1;
  }
  if (hpam_check_rules(h, gas ? hpam_gas_rules : hpam_curves_rules, nh, curves, why, len) >= 0)
    return -1;
  size_t want = gas ? hpam_expected(nh, h[HPAM_GAS_N_P], h[HPAM_GAS_N_E], 4)
                    : hpam_expected(nh, h[HPAM_CURVES_N_P], h[HPAM_CURVES_N_E],
                                    h[HPAM_CURVES_NF]);
  if (want == 0 || (uint64_t)*size != (uint64_t)want) {
    snprintf(why, len, "has %lld values, expected %llu", (long long)*size,
             (unsigned long long)want);
    return -1;
  }
  if (nodes) {
    for (mjtSize k = nh; k < *size; k++) {
      if (!isfinite(h[k])) {
        snprintf(why, len, "value %lld (a node) is %g: node values must be finite",
                 (long long)k, h[k]);
        return -1;
      }
    }
  }
  memcpy(hcopy, h, sizeof(mjtNum) * (size_t)nh);
  return 0;
}

/* field gas (0: curves, 1: gas) of m for instance s, as last validated in hcopy at (*adr,
   *size): validated again when it changed (the gas block against the curves header s->ch).
   Its header pointer, or NULL (warned once) with *adr = -1. changed: set to 1 when revalidated */
static const mjtNum* hpam_refresh(const mjModel* m, hpam_instance* s, int gas, mjtNum* hcopy,
                                  mjtSize* hadr, mjtSize* hsize, int* changed) {
  const int id = gas ? s->gas : s->numeric;
  const size_t nh = gas ? HPAM_GAS_HEADER : HPAM_CURVES_HEADER;
  mjtSize adr, size;
  const mjtNum* h = hpam_field(m, id, &adr, &size);
  if (h && adr == *hadr && size == *hsize && !memcmp(h, hcopy, sizeof(mjtNum) * nh)) return h;
  char why[256];
  if (hpam_validate(m, id, gas, gas ? s->ch : NULL, 0, hcopy, hadr, hsize, why, sizeof(why))) {
    *hadr = -1;
    if (!s->warned) {
      s->warned = 1;
      mju_warning("hpam.muscle: the %s field %s after the data was made: its muscles' "
                  "forces are NaN until it is valid again", gas ? "gas" : "curves", why);
    }
    return NULL;
  }
  if (changed) *changed = 1;
  return m->numeric_data + *hadr;
}

/* the curves header of m for instance s, valid, or NULL (warned once); with the gas model, the
   gas header in *gas_out. Cheap when nothing changed: two memcmp (see Safety above) */
static const mjtNum* hpam_current(const mjModel* m, hpam_instance* s, const mjtNum** gas_out) {
  int changed = 0;
  const mjtNum* h = hpam_refresh(m, s, 0, s->ch, &s->cadr, &s->csize, &changed);
  if (!h) return NULL;
  if (changed) s->gadr = -1; /* the gas block is checked against the curves again */
  if (s->gas >= 0) {
    const mjtNum* g = hpam_refresh(m, s, 1, s->gh, &s->gadr, &s->gsize, NULL);
    if (!g) return NULL;
    *gas_out = g;
  }
  return h;
}

/* whether instance has the gas model (its "gas" config attribute is set) */
static int hpam_has_gas(const mjModel* m, int instance) {
  const char* g = mj_getPluginConfig(m, instance, "gas");
  return g && g[0];
}

/* The pressures are actuator activations, MuJoCo's own state. With the gas model the instance
   also keeps an air meter in its plugin state (part of mjData's state: saved, restored and
   batched with it): HPAM_AIR values per actuator of the model, in actuator order (the rows of
   actuators that are not this instance's muscles stay unused: the model's actuators are known
   when the state is sized, their plugin ids not yet):
     [0] the chamber's gas mass (kg) when last metered, NaN: not yet (set at the next forward)
     [1] mass drawn from the supply (kg: the sum of the physics steps' gains)
     [2] mass vented (kg: the sum of the steps' losses)
   metered after every time integration (hpam_advance), as the Python AirMeter
   (hpam_robot.analysis.air) does after every physics step. Without the gas model: no state. */
#define HPAM_AIR 3
static int hpam_nstate(const mjModel* m, int instance) {
  return hpam_has_gas(m, instance) ? HPAM_AIR * (int)m->nactuator : 0;
}

/* check the model's actuators of this instance and its curves; 0 on success */
static int hpam_check(const mjModel* m, int instance, hpam_instance* out) {
  char why[256];
  const char* name = mj_getPluginConfig(m, instance, "curves");
  if (!name || !name[0]) {
    mju_warning("hpam.muscle: instance %d has no 'curves' config attribute", instance);
    return -1;
  }
  int id = mj_name2id(m, mjOBJ_NUMERIC, name);
  if (id < 0) {
    mju_warning("hpam.muscle: no custom numeric field named '%s'", name);
    return -1;
  }
  if (hpam_validate(m, id, 0, NULL, 1, out->ch, &out->cadr, &out->csize, why, sizeof(why))) {
    mju_warning("hpam.muscle: numeric '%s' %s", name, why);
    return -1;
  }
  const int nf = (int)out->ch[HPAM_CURVES_NF];
  double pad_gain = 0.0;
  const char* pg = mj_getPluginConfig(m, instance, "pad_gain");
  if (pg && pg[0]) {
    char* end = NULL;
    pad_gain = strtod(pg, &end);
    if (end == pg || *end != '\0' || !(pad_gain > 0 && pad_gain < 1e12)) {
      mju_warning("hpam.muscle: pad_gain must be a number in (0, 1e12) N/m, got '%s'", pg);
      return -1;
    }
  }
  int gas = -1;
  const char* gname = mj_getPluginConfig(m, instance, "gas");
  out->gadr = out->gsize = -1;
  if (gname && gname[0]) {
    gas = mj_name2id(m, mjOBJ_NUMERIC, gname);
    if (gas < 0) {
      mju_warning("hpam.muscle: no custom numeric field named '%s'", gname);
      return -1;
    }
    if (hpam_validate(m, gas, 1, out->ch, 1, out->gh, &out->gadr, &out->gsize, why,
                      sizeof(why))) {
      mju_warning("hpam.muscle: numeric '%s' %s", gname, why);
      return -1;
    }
  }
  double alpha = 0.0;
  const char* im = mj_getPluginConfig(m, instance, "implicit");
  if (im && im[0]) {
    char* end = NULL;
    alpha = strtod(im, &end);
    if (end == im || *end != '\0' || !(alpha > 0 && alpha <= 4.0) || gas < 0) {
      mju_warning("hpam.muscle: implicit must be a number in (0, 4] and needs the gas model, "
                  "got '%s'", im);
      return -1;
    }
  }
  const int want_act = alpha > 0 ? 2 : 1;
  int have_muscle = 0, count = 0;
  for (int i = 0; i < m->nactuator; i++) {
    if (m->actuator_plugin[i] != instance) continue;
    count++;
    int dyn = m->actuator_dyntype[i];
    if (m->actuator_ctrlnum[i] != 1 || m->actuator_outnum[i] != 1) {
      mju_warning("hpam.muscle: actuator %d must have one control and one output", i);
      return -1;
    }
    if (m->actuator_ctrladr[i] < 0 || m->actuator_ctrladr[i] >= m->nu ||
        m->actuator_outadr[i] < 0 || m->actuator_outadr[i] >= m->nout ||
        (m->actuator_actnum[i] &&
         (m->actuator_actadr[i] < 0 || m->actuator_actadr[i] >= m->na))) {
      mju_warning("hpam.muscle: actuator %d: control, output or activation address out of "
                  "range", i);
      return -1;
    }
    if (m->actuator_trntype[i] == mjTRN_TENDON) {
      have_muscle = 1;
      double tau = m->actuator_dynprm[i * mjNDYN];
      if (gas >= 0) {
        if (!(dyn == mjDYN_USER && m->actuator_actnum[i] == want_act)) {
          mju_warning("hpam.muscle: with the gas model, muscle actuator %d needs dyntype user "
                      "with actdim %d", i, want_act);
          return -1;
        }
        if (m->actuator_actadr[i] + want_act > m->na) {
          mju_warning("hpam.muscle: actuator %d: activation address out of range", i);
          return -1;
        }
        if (alpha > 0) {
          const mjtNum* g = m->actuator_gainprm + (size_t)i * mjNGAIN;
          if (m->actuator_gaintype[i] != mjGAIN_AFFINE || g[0] != 0 || g[1] != 0 ||
              g[2] != -1.0 || m->actuator_biastype[i] != mjBIAS_NONE ||
              m->actuator_actlimited[i] || m->actuator_forcelimited[i]) {
            mju_warning("hpam.muscle: with implicit, muscle actuator %d needs gaintype affine "
                        "with gainprm [0, 0, -1], no bias, no act or force limits", i);
            return -1;
          }
        }
      } else if (!((dyn == mjDYN_NONE && m->actuator_actnum[i] == 0) ||
            ((dyn == mjDYN_FILTEREXACT || dyn == mjDYN_FILTER) && m->actuator_actnum[i] == 1))) {
        mju_warning("hpam.muscle: muscle actuator %d needs dyntype none, or filter/filterexact "
                    "with actdim 1", i);
        return -1;
      } else if ((dyn == mjDYN_FILTEREXACT && !(isfinite(tau) && tau >= 0)) ||
                 (dyn == mjDYN_FILTER && !(isfinite(tau) && tau > 0))) {
        mju_warning("hpam.muscle: muscle actuator %d: the valve time constant dynprm[0] = %g s "
                    "must be finite and > 0 (>= 0 with filterexact)", i, tau);
        return -1;
      }
    } else if (m->actuator_trntype[i] == mjTRN_JOINT) {
      if (!have_muscle || nf < 2 || !(pad_gain > 0) || m->actuator_actnum[i] != 0) {
        mju_warning("hpam.muscle: pad actuator %d must follow a muscle, without activation, "
                    "with pad curves (nf = 2) and a pad_gain", i);
        return -1;
      }
    } else {
      mju_warning("hpam.muscle: actuator %d: transmission must be a tendon or a joint", i);
      return -1;
    }
  }
  if (!count) {
    mju_warning("hpam.muscle: instance %d drives no actuator", instance);
    return -1;
  }
  out->numeric = id;
  out->pad_gain = pad_gain;
  out->gas = gas;
  out->alpha = alpha;
  out->warned = 0;
  out->dt = out->tau = -1.0;
  out->keep = 0.0;
  return 0;
}

static int hpam_init(const mjModel* m, mjData* d, int instance) {
  hpam_instance* s = (hpam_instance*)calloc(1, sizeof(hpam_instance));
  if (!s) return -1;
  if (hpam_check(m, instance, s) != 0) {
    free(s);
    return -1;
  }
  d->plugin_data[instance] = (uintptr_t)s;
  return 0;
}

static void hpam_destroy(mjData* d, int instance) {
  free((void*)d->plugin_data[instance]);
  d->plugin_data[instance] = 0;
}

static void hpam_copy(mjData* dest, const mjModel* m, const mjData* src, int instance) {
  (void)m;
  const hpam_instance* a = (const hpam_instance*)src->plugin_data[instance];
  hpam_instance* b = (hpam_instance*)dest->plugin_data[instance];
  if (a && b) *b = *a;
}

static void hpam_reset(const mjModel* m, mjtNum* plugin_state, void* plugin_data, int instance) {
  (void)plugin_data;
  if (!plugin_state) return;
  const mjtSize n = m->plugin_statenum[instance] / HPAM_AIR;
  for (mjtSize k = 0; k < n; k++) { /* nothing metered yet: the next forward sets the mass */
    plugin_state[HPAM_AIR * k] = NAN;
    plugin_state[HPAM_AIR * k + 1] = 0.0;
    plugin_state[HPAM_AIR * k + 2] = 0.0;
  }
}

/* MuJoCo's test of a control: NaN, inf or beyond mjMAXVAL */
static int hpam_bad(double x) {
  return !(x >= -mjMAXVAL && x <= mjMAXVAL);
}

/* whether MuJoCo treats every control as 0 this step (one is bad; see Safety above) */
static int hpam_ctrl_bad(const mjModel* m, const mjData* d) {
  for (mjtSize k = 0; k < m->nu; k++) {
    if (hpam_bad(d->ctrl[k])) return 1;
  }
  return 0;
}

/* the command of muscle actuator i, clamped to its control's ctrlrange as MuJoCo clamps
   controls (0 when the step's controls are bad) */
static double hpam_command(const mjModel* m, const mjData* d, int i, int ctrl_bad) {
  int c = m->actuator_ctrladr[i];
  if (ctrl_bad) return 0.0; /* MuJoCo's zeroed controls are not clamped again */
  double u = d->ctrl[c];
  if (m->actuator_ctrllimited[c]) {
    const mjtNum* r = m->actuator_ctrlrange + 2 * c;
    u = u < r[0] ? r[0] : (u > r[1] ? r[1] : u);
  }
  return u;
}

/* pressure (kPa) the force of muscle actuator i uses */
static double hpam_pressure(const mjModel* m, const mjData* d, int i, hpam_instance* s,
                            int ctrl_bad) {
  int adr = m->actuator_actadr[i];
  if (adr < 0) return hpam_command(m, d, i, ctrl_bad); /* ideal valve: the command */
  double act = d->act[adr];
  if (!m->actuator_actearly[i]) return act;
  /* the next activation, as mj_nextActivation integrates it at the end of the step */
  double act_dot = d->act_dot[adr];
  if (m->actuator_dyntype[i] == mjDYN_FILTEREXACT) {
    double tau = m->actuator_dynprm[i * mjNDYN];
    tau = mjMINVAL > tau ? mjMINVAL : tau;
    if (tau != s->tau || m->opt.timestep != s->dt) {
      s->tau = tau;
      s->dt = m->opt.timestep;
      s->keep = 1 - exp(-m->opt.timestep / tau);
    }
    act = act + act_dot * tau * s->keep;
  } else {
    act = act + act_dot * m->opt.timestep;
  }
  if (m->actuator_actlimited[i]) {
    const mjtNum* r = m->actuator_actrange + 2 * i;
    act = act < r[0] ? r[0] : (act > r[1] ? r[1] : act);
  }
  return act;
}

/* dF/dL (N/m) and dF/dp (N/kPa) of the force curve (field 0) at tendon length L and pressure
   p: the bilinear cell's slopes, 0 along an axis where the lookup is clamped */
static void hpam_force_slopes(const mjtNum* h, double L, double p, double* dfdl,
                              double* dfdp) {
  const int n_p = (int)h[HPAM_CURVES_N_P], n_e = (int)h[HPAM_CURVES_N_E];
  const int nf = (int)h[HPAM_CURVES_NF];
  const double a1 = h[HPAM_CURVES_A1], inv_dp = h[HPAM_CURVES_INV_DP];
  const double x_lo = h[HPAM_CURVES_X_LO], x_hi = h[HPAM_CURVES_X_HI];
  const mjtNum* V = h + HPAM_CURVES_HEADER;
  const size_t row = (size_t)(n_e + 1) * (size_t)nf;
  double x = L * a1 + h[HPAM_CURVES_A0], y = p * inv_dp;
  /* the slopes of the function the force evaluates: 0 along an axis where it is clamped
     (beyond h_max the fiber stop holds the muscle; below p = 0 the force is F(L, 0)) */
  int in_x = x > x_lo && x < x_hi, in_y = y > 0.0 && y < (double)n_p;
  if (!(x >= x_lo)) x = x_lo;
  if (x > x_hi) x = x_hi;
  if (!(y >= 0.0)) y = 0.0;
  if (y > (double)n_p) y = (double)n_p;
  int ix = (int)x, iy = (int)y;
  double fx = x - (double)ix, fy = y - (double)iy;
  int has_x = ix < n_e, has_y = iy < n_p;
  const mjtNum* v00 = V + (size_t)iy * row + (size_t)ix * (size_t)nf;
  double c0 = v00[0];
  double c1 = has_x ? v00[nf] - c0 : 0.0;
  double c2 = has_y ? v00[row] - c0 : 0.0;
  double c3 = (has_x && has_y) ? ((v00[row + nf] - v00[row]) - v00[nf]) + c0 : 0.0;
  *dfdl = in_x ? (c1 + fy * c3) * a1 : 0.0;
  *dfdp = in_y ? (c2 + fx * c3) * inv_dp : 0.0;
}

/* whether MuJoCo's step solves velocity derivatives implicitly (the implicit stiffness) */
static int hpam_implicit_step(const mjModel* m) {
  return m->opt.integrator == mjINT_IMPLICIT || m->opt.integrator == mjINT_IMPLICITFAST ||
         m->opt.integrator == mjINT_DISCRETE;
}

static void hpam_compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  (void)capability_bit;
  hpam_instance* s = (hpam_instance*)d->plugin_data[instance];
  if (!s) return;
  const mjtNum* gas = NULL;
  const mjtNum* h = hpam_current(m, s, &gas);
  if (!h) { /* invalid data: never read; NaN forces make MuJoCo warn and reset */
    for (int i = 0; i < m->nactuator; i++) {
      if (m->actuator_plugin[i] == instance) d->actuator_force[m->actuator_outadr[i]] = NAN;
    }
    return;
  }
  const int n_p = (int)h[HPAM_CURVES_N_P], n_e = (int)h[HPAM_CURVES_N_E];
  const int nf = (int)h[HPAM_CURVES_NF];
  const double a0 = h[HPAM_CURVES_A0], a1 = h[HPAM_CURVES_A1];
  const double x_lo = h[HPAM_CURVES_X_LO], x_hi = h[HPAM_CURVES_X_HI];
  const double inv_dp = h[HPAM_CURVES_INV_DP];
  const double y_hi = (double)n_p;
  const mjtNum* V = h + HPAM_CURVES_HEADER;
  const size_t row = (size_t)(n_e + 1) * (size_t)nf;
  const int ctrl_bad = hpam_ctrl_bad(m, d);
  double target = 0.0; /* pad target of the last muscle */
  for (int i = 0; i < m->nactuator; i++) {
    if (m->actuator_plugin[i] != instance) continue;
    int oadr = m->actuator_outadr[i];
    if (m->actuator_trntype[i] == mjTRN_TENDON) {
      double p = hpam_pressure(m, d, i, s, ctrl_bad);
      if (hpam_bad(p)) { /* a NaN or huge pressure: NaN out, as MuJoCo's own actuators */
        d->actuator_force[oadr] = NAN;
        target = NAN;
        continue;
      }
      double x = d->actuator_length[oadr] * a1;
      x = x + a0;
      if (!(x >= x_lo)) x = x_lo; /* NaN -> x_lo: never index outside the table */
      if (x > x_hi) x = x_hi;
      double y = p * inv_dp;
      if (!(y >= 0.0)) y = 0.0;
      if (y > y_hi) y = y_hi;
      int ix = (int)x, iy = (int)y;
      double fx = x - (double)ix, fy = y - (double)iy;
      double fxy = fx * fy;
      int has_x = ix < n_e, has_y = iy < n_p;
      const mjtNum* v00 = V + (size_t)iy * row + (size_t)ix * (size_t)nf;
      for (int f = 0; f < nf; f++) {
        double c0 = v00[f];
        double c1 = has_x ? v00[nf + f] - c0 : 0.0;
        double c2 = has_y ? v00[row + f] - c0 : 0.0;
        double c3 = (has_x && has_y) ? ((v00[row + nf + f] - v00[row + f]) - v00[nf + f]) + c0
                                     : 0.0;
        double val = c0 + fx * c1;
        val = val + fy * c2;
        val = val + fxy * c3;
        if (f == 0) {
          if (s->alpha > 0) { /* the damping's explicit part, -D v (see implicit stiffness) */
            int adr = m->actuator_actadr[i] + 1;
            double D = d->act[adr] + d->act_dot[adr] * m->opt.timestep;
            val = hpam_bad(D) ? NAN : val - D * d->actuator_velocity[oadr];
          }
          d->actuator_force[oadr] = val;
        } else {
          target = val;
        }
      }
    } else { /* a pad: the native position servo's arithmetic */
      double kp = s->pad_gain;
      double force = kp * target;
      double bias = 0.0 + (-kp) * d->actuator_length[oadr];
      bias = bias + 0.0 * d->actuator_velocity[oadr];
      d->actuator_force[oadr] = force + bias;
    }
  }
}

/* the volume table's cell at tendon length L (m) and pressure p (kPa), and the offsets fx, fy in
   it; NaN or out-of-range coordinates are held at the table's edge (never index outside it) */
static const mjtNum* hpam_vol_cell(const mjtNum* g, double L, double p, double* fx,
                                   double* fy) {
  const int n_e = (int)g[HPAM_GAS_N_E];
  const double x_hi = g[HPAM_GAS_X_HI], y_hi = g[HPAM_GAS_Y_HI];
  double x = L * g[HPAM_GAS_A1] + g[HPAM_GAS_A0];
  if (!(x >= 0.0)) x = 0.0;
  if (x > x_hi) x = x_hi;
  double y = p * g[HPAM_GAS_INV_DP];
  if (!(y >= 0.0)) y = 0.0;
  if (y > y_hi) y = y_hi;
  int ix = (int)x, iy = (int)y;
  *fx = x - (double)ix;
  *fy = y - (double)iy;
  return g + HPAM_GAS_HEADER + 4 * ((size_t)iy * (size_t)(n_e + 1) + (size_t)ix);
}

/* dp/dt (kPa/s) of the gas model: ChamberModel.pressure_rate_kpa_s, operation for operation;
   dpdl (if not NULL): d(dp/dt)/dLdot = dp/dL at fixed gas mass (kPa/m), the gas spring */
static double hpam_gas_rate(const mjtNum* g, double p, double u, double L, double Ldot,
                            double* dpdl) {
  const double a0 = g[HPAM_GAS_A0], a1 = g[HPAM_GAS_A1], x_hi = g[HPAM_GAS_X_HI];
  const double n = g[HPAM_GAS_N], rt = g[HPAM_GAS_RT], k_flow = g[HPAM_GAS_K_FLOW];
  const double b = g[HPAM_GAS_B], inv_1mb = g[HPAM_GAS_INV_1MB];
  const double g_lin = g[HPAM_GAS_G_LIN], p_atm = g[HPAM_GAS_P_ATM];
  const double p_supply = g[HPAM_GAS_SUPPLY], v_tube = g[HPAM_GAS_V_TUBE];
  const double dvdp_scale = g[HPAM_GAS_DVDP_SCALE], r_lin = g[HPAM_GAS_R_LIN];
  double xr = L * a1 + a0;
  int moving = (xr >= 0.0) && (xr <= x_hi);
  double fx, fy;
  const mjtNum* c = hpam_vol_cell(g, L, p, &fx, &fy);
  double v = c[0] + fx * c[1];
  v = v + fy * c[2];
  v = v + (fx * fy) * c[3];
  double dvdx = c[1] + fy * c[3];
  double dvdy = c[2] + fx * c[3];
  double dvdt = moving ? dvdx * (a1 * Ldot) : 0.0;
  double P = (p + p_atm) * 1e3;
  double S, k;
  if (g[HPAM_GAS_MODE] == 0.0) { /* regulator: the setpoint */
    S = (u + p_atm) * 1e3;
    k = k_flow;
  } else {           /* valve: supply or atmosphere */
    S = u > 0.0 ? p_supply : p_atm * 1e3;
    k = fabs(u) * k_flow;
  }
  int fill = S >= P;
  double up = fill ? S : P, dn = fill ? P : S;
  double r = dn / up;
  double s = (r - b) * inv_1mb;
  double phi;
  if (r <= b) {
    phi = 1.0;
  } else if (r < r_lin) {
    double w = 1.0 - s * s;
    phi = sqrt(w > 0.0 ? w : 0.0);
  } else {
    phi = (1.0 - r) * g_lin;
  }
  double q = (k * up) * phi;
  if (!fill) q = -q;
  double num = n * (rt * q - P * dvdt);
  double den = (v + v_tube) + n * P * (dvdy * dvdp_scale);
  if (dpdl) *dpdl = moving ? -((n * P * (dvdx * a1)) / den) * 1e-3 : 0.0;
  return (num / den) * 1e-3;
}

/* gas mass (kg) of a chamber (muscle + tube) at pressure p (kPa) and tendon length L (m): the
   ideal gas P V / (R_s T) at the volume the rate uses (ChamberModel.air_mass_kg) */
static double hpam_air_mass(const mjtNum* g, double p, double L) {
  double fx, fy;
  const mjtNum* c = hpam_vol_cell(g, L, p, &fx, &fy);
  double v = c[0] + fx * c[1];
  v = v + fy * c[2];
  v = v + (fx * fy) * c[3];
  return (p + g[HPAM_GAS_P_ATM]) * 1e3 * (v + g[HPAM_GAS_V_TUBE]) / g[HPAM_GAS_RT];
}

/* the air meter in the instance's state (hpam_nstate): each muscle's gas mass now against the
   last metered one; init: only set the masses not metered yet (NaN) */
static void hpam_meter(const mjModel* m, mjData* d, int instance, const mjtNum* g, int init) {
  if (m->plugin_statenum[instance] != HPAM_AIR * m->nactuator) return;
  mjtNum* st = d->plugin_state + m->plugin_stateadr[instance];
  for (int i = 0; i < m->nactuator; i++) {
    if (m->actuator_plugin[i] != instance || m->actuator_trntype[i] != mjTRN_TENDON) continue;
    mjtNum* a = st + HPAM_AIR * i;
    if (init && !isnan(a[0])) continue;
    double mass = hpam_air_mass(g, d->act[m->actuator_actadr[i]],
                                d->actuator_length[m->actuator_outadr[i]]);
    if (!isnan(a[0])) {
      double dm = mass - a[0]; /* a NaN stays in both sums, as in the Python meter */
      if (isnan(dm)) {
        a[1] += dm;
        a[2] += dm;
      } else if (dm > 0.0) {
        a[1] += dm;
      } else {
        a[2] -= dm;
      }
    }
    a[0] = mass;
  }
}

static void hpam_act_dot(const mjModel* m, mjData* d, int instance) {
  hpam_instance* s = (hpam_instance*)d->plugin_data[instance];
  if (!s || s->gas < 0) return;
  const mjtNum* g = NULL;
  const mjtNum* h = hpam_current(m, s, &g);
  const int ok = h != NULL;
  const int ctrl_bad = hpam_ctrl_bad(m, d);
  const int implicit = s->alpha > 0 && hpam_implicit_step(m);
  const double dt = m->opt.timestep;
  for (int i = 0; i < m->nactuator; i++) {
    if (m->actuator_plugin[i] != instance || m->actuator_trntype[i] != mjTRN_TENDON) continue;
    int adr = m->actuator_actadr[i], oadr = m->actuator_outadr[i];
    double L = d->actuator_length[oadr], dpdl = 0.0;
    double rate = ok ? hpam_gas_rate(g, d->act[adr], hpam_command(m, d, i, ctrl_bad), L,
                                     d->actuator_velocity[oadr], implicit ? &dpdl : NULL)
                     : NAN;
    d->act_dot[adr] = rate;
    if (s->alpha > 0) { /* the next damping coefficient D = alpha dt K (or 0) */
      double D = 0.0;
      if (implicit && ok) {
        double p_next = d->act[adr] + rate * dt; /* the force's pressure (actearly) */
        double dfdl, dfdp;
        hpam_force_slopes(h, L, p_next, &dfdl, &dfdp);
        double K = -(dfdl + dfdp * dpdl);
        D = isfinite(K) && K > 0.0 ? s->alpha * dt * K : 0.0;
      }
      d->act_dot[adr + 1] = dt > 0.0 ? (D - d->act[adr + 1]) / dt : 0.0;
    }
  }
  if (ok) hpam_meter(m, d, instance, g, 1); /* after a reset: the mass to meter from */
}

/* after every time integration: the chambers' new pressures (act) at the lengths the step used
   (actuator_length is computed before integration), as the Python meter reads them after
   mj_step */
static void hpam_advance(const mjModel* m, mjData* d, int instance) {
  hpam_instance* s = (hpam_instance*)d->plugin_data[instance];
  if (!s || s->gas < 0) return;
  const mjtNum* g = NULL;
  if (hpam_current(m, s, &g)) hpam_meter(m, d, instance, g, 0);
}

mjPLUGIN_LIB_INIT(hpam_muscle) {
  mjpPlugin plugin;
  mjp_defaultPlugin(&plugin);
  plugin.name = "hpam.muscle";
  plugin.capabilityflags |= mjPLUGIN_ACTUATOR;
  plugin.nattribute = sizeof(hpam_attributes) / sizeof(hpam_attributes[0]);
  plugin.attributes = hpam_attributes;
  plugin.nstate = hpam_nstate;
  plugin.init = hpam_init;
  plugin.destroy = hpam_destroy;
  plugin.copy = hpam_copy;
  plugin.reset = hpam_reset;
  plugin.compute = hpam_compute;
  plugin.actuator_act_dot = hpam_act_dot;
  plugin.advance = hpam_advance;
  mjp_registerPlugin(&plugin);
}
