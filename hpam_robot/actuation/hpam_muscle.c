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
 * Config attributes of an instance:
 *   curves     name of the <custom><numeric> field that holds the resampled curves (below)
 *   pad_gain   pad servo stiffness (N/m), needed when the instance has pad actuators
 *   gas        name of the <custom><numeric> field of the gas model (optional)
 *
 * Layout of the gas field (all mjtNum), version 1:
 *   [0] 1 (version)  [1] mode (0: regulator, 1: valve)  [2] n_p  [3] n_e (as the curves')
 *   [4] a0  [5] a1  [6] x_hi  [7] inv_dp  [8] y_hi  [9] n (polytropic)  [10] R_s T (J/kg)
 *   [11] k_flow = C rho0 sqrt(T0/T) (kg/(s Pa))  [12] b  [13] 1 / (1 - b)  [14] linear slope
 *   [15] p_atm (kPa)  [16] supply (Pa, absolute)  [17] V_tube (m^3)  [18] dV/dy -> dV/dP
 *   [19] r_lin  [20 ...] volume cells C[iy][ix][k] (m^3), k = 0..3 (c0..c3), iy in [0, n_p],
 *   ix in [0, n_e] (padding cells past the last node have c1, c2, c3 = 0)
 *
 * Layout of the curves field (all mjtNum), version 1:
 *   [0] 1 (version)  [1] n_p  [2] n_e  [3] nf (1: force; 2: force and pad target)
 *   [4] a0  [5] a1  [6] x_lo  [7] x_hi  [8] inv_dp  [9] p_max (kPa)
 *   [10 ...] node values V[iy][ix][f], iy in [0, n_p], ix in [0, n_e], f in [0, nf)
 * The lookup is exactly MuscleCurves/MuscleBank's: x = clip(a1 L + a0, x_lo, x_hi) (L the
 * tendon length, m), y = clip(p inv_dp, 0, n_p), cell (ix, iy) = (int) (x, y), fx = x - ix,
 * fy = y - iy, value = ((c0 + fx c1) + fy c2) + (fx fy) c3 with c0 = V00, c1 = V01 - V00,
 * c2 = V10 - V00, c3 = ((V11 - V10) - V01) + V00 (c1, c2, c3 = 0 past the last node).
 */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>
#include <mujoco/mjplugin.h>

#define HPAM_HEADER 10
#define HPAM_GAS_HEADER 20

typedef struct {
  int numeric;     /* id of the curves field */
  double pad_gain; /* N/m */
  int gas;         /* id of the gas field, -1 without the gas model */
  /* 1 - exp(-dt / tau) of the last (dt, tau) seen: MuJoCo's filterexact expression, computed
     once instead of every step (again whenever dt or tau changes) */
  double dt, tau, keep;
} hpam_instance;

static const char* const hpam_attributes[] = {"curves", "pad_gain", "gas"};

/* check the gas field against the curves' grid; its id or -1 (with a warning) */
static int hpam_check_gas(const mjModel* m, const char* name, int n_p, int n_e) {
  int id = mj_name2id(m, mjOBJ_NUMERIC, name);
  if (id < 0) {
    mju_warning("hpam.muscle: no custom numeric field named '%s'", name);
    return -1;
  }
  const mjtNum* g = m->numeric_data + m->numeric_adr[id];
  int size = m->numeric_size[id];
  if (size < HPAM_GAS_HEADER || g[0] != 1.0 || !(g[1] == 0.0 || g[1] == 1.0) ||
      g[2] != (double)n_p || g[3] != (double)n_e) {
    mju_warning("hpam.muscle: numeric '%s' is not a version-1 gas field on the curves' grid",
                name);
    return -1;
  }
  if (size != HPAM_GAS_HEADER + (n_p + 1) * (n_e + 1) * 4) {
    mju_warning("hpam.muscle: numeric '%s' has %d values, expected %d", name, size,
                HPAM_GAS_HEADER + (n_p + 1) * (n_e + 1) * 4);
    return -1;
  }
  if (!(g[9] >= 1.0 && g[10] > 0 && g[11] > 0 && g[12] >= 0 && g[12] < 1 && g[15] > 0 &&
        g[16] > 0 && g[17] >= 0 && g[19] > g[12] && g[19] < 1)) {
    mju_warning("hpam.muscle: numeric '%s' has an invalid header", name);
    return -1;
  }
  return id;
}

static int hpam_nstate(const mjModel* m, int instance) {
  (void)m;
  (void)instance;
  return 0; /* the pressures are actuator activations, MuJoCo's own state */
}

/* check the model's actuators of this instance and its curves; 0 on success */
static int hpam_check(const mjModel* m, int instance, hpam_instance* out) {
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
  const mjtNum* h = m->numeric_data + m->numeric_adr[id];
  int size = m->numeric_size[id];
  if (size < HPAM_HEADER || h[0] != 1.0) {
    mju_warning("hpam.muscle: numeric '%s' is not a version-1 curve field", name);
    return -1;
  }
  double np_ = h[1], ne_ = h[2], nf_ = h[3];
  if (!(np_ >= 1 && ne_ >= 1 && (nf_ == 1 || nf_ == 2) && np_ == floor(np_) &&
        ne_ == floor(ne_) && np_ < 1e6 && ne_ < 1e7)) {
    mju_warning("hpam.muscle: numeric '%s' has invalid sizes", name);
    return -1;
  }
  int n_p = (int)np_, n_e = (int)ne_, nf = (int)nf_;
  if (size != HPAM_HEADER + (n_p + 1) * (n_e + 1) * nf) {
    mju_warning("hpam.muscle: numeric '%s' has %d values, expected %d", name, size,
                HPAM_HEADER + (n_p + 1) * (n_e + 1) * nf);
    return -1;
  }
  if (!(h[6] >= 0 && h[6] <= h[7] && h[7] <= n_e && h[8] > 0 && h[9] > 0)) {
    mju_warning("hpam.muscle: numeric '%s' has an invalid header", name);
    return -1;
  }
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
  if (gname && gname[0]) {
    gas = hpam_check_gas(m, gname, n_p, n_e);
    if (gas < 0) return -1;
  }
  int have_muscle = 0, count = 0;
  for (int i = 0; i < m->nu; i++) {
    if (m->actuator_plugin[i] != instance) continue;
    count++;
    int dyn = m->actuator_dyntype[i];
    if (m->actuator_trntype[i] == mjTRN_TENDON) {
      have_muscle = 1;
      if (gas >= 0) {
        if (!(dyn == mjDYN_USER && m->actuator_actnum[i] == 1)) {
          mju_warning("hpam.muscle: with the gas model, muscle actuator %d needs dyntype user "
                      "with actdim 1", i);
          return -1;
        }
      } else if (!((dyn == mjDYN_NONE && m->actuator_actnum[i] == 0) ||
            ((dyn == mjDYN_FILTEREXACT || dyn == mjDYN_FILTER) && m->actuator_actnum[i] == 1))) {
        mju_warning("hpam.muscle: muscle actuator %d needs dyntype none, or filter/filterexact "
                    "with actdim 1", i);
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
    if (m->actuator_ctrlnum[i] != 1 || m->actuator_outnum[i] != 1) {
      mju_warning("hpam.muscle: actuator %d must have one control and one output", i);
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
  out->dt = out->tau = -1.0;
  out->keep = 0.0;
  return 0;
}

static int hpam_init(const mjModel* m, mjData* d, int instance) {
  hpam_instance* s = (hpam_instance*)malloc(sizeof(hpam_instance));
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
  (void)m;
  (void)plugin_state;
  (void)plugin_data;
  (void)instance;
}

/* pressure (kPa) the force of muscle actuator i uses */
static double hpam_pressure(const mjModel* m, const mjData* d, int i, hpam_instance* s) {
  int adr = m->actuator_actadr[i];
  if (adr < 0) { /* ideal valve: the (clamped) command */
    double u = d->ctrl[m->actuator_ctrladr[i]];
    if (m->actuator_ctrllimited[i]) {
      const mjtNum* r = m->actuator_ctrlrange + 2 * i;
      u = u < r[0] ? r[0] : (u > r[1] ? r[1] : u);
    }
    return u;
  }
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

static void hpam_compute(const mjModel* m, mjData* d, int instance, int capability_bit) {
  (void)capability_bit;
  hpam_instance* s = (hpam_instance*)d->plugin_data[instance];
  const mjtNum* h = m->numeric_data + m->numeric_adr[s->numeric];
  const int n_p = (int)h[1], n_e = (int)h[2], nf = (int)h[3];
  const double a0 = h[4], a1 = h[5], x_lo = h[6], x_hi = h[7], inv_dp = h[8];
  const double y_hi = (double)n_p;
  const mjtNum* V = h + HPAM_HEADER;
  const int row = (n_e + 1) * nf;
  double target = 0.0; /* pad target of the last muscle */
  for (int i = 0; i < m->nu; i++) {
    if (m->actuator_plugin[i] != instance) continue;
    int oadr = m->actuator_outadr[i];
    if (m->actuator_trntype[i] == mjTRN_TENDON) {
      double x = d->actuator_length[oadr] * a1;
      x = x + a0;
      if (!(x >= x_lo)) x = x_lo; /* NaN -> x_lo: never index outside the table */
      if (x > x_hi) x = x_hi;
      double y = hpam_pressure(m, d, i, s) * inv_dp;
      if (!(y >= 0.0)) y = 0.0;
      if (y > y_hi) y = y_hi;
      int ix = (int)x, iy = (int)y;
      double fx = x - (double)ix, fy = y - (double)iy;
      double fxy = fx * fy;
      int has_x = ix < n_e, has_y = iy < n_p;
      const mjtNum* v00 = V + iy * row + ix * nf;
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

/* the command of muscle actuator i (clamped to its ctrlrange, as MuJoCo clamps controls) */
static double hpam_command(const mjModel* m, const mjData* d, int i) {
  double u = d->ctrl[m->actuator_ctrladr[i]];
  if (m->actuator_ctrllimited[i]) {
    const mjtNum* r = m->actuator_ctrlrange + 2 * i;
    u = u < r[0] ? r[0] : (u > r[1] ? r[1] : u);
  }
  return u;
}

/* dp/dt (kPa/s) of the gas model: ChamberModel.pressure_rate_kpa_s, operation for operation */
static double hpam_gas_rate(const mjtNum* g, double p, double u, double L, double Ldot) {
  const int n_e = (int)g[3];
  const double a0 = g[4], a1 = g[5], x_hi = g[6], inv_dp = g[7], y_hi = g[8];
  const double n = g[9], rt = g[10], k_flow = g[11], b = g[12], inv_1mb = g[13];
  const double g_lin = g[14], p_atm = g[15], p_supply = g[16], v_tube = g[17];
  const double dvdp_scale = g[18], r_lin = g[19];
  const mjtNum* cells = g + HPAM_GAS_HEADER;
  double xr = L * a1 + a0;
  int moving = (xr >= 0.0) && (xr <= x_hi);
  double x = xr > 0.0 ? xr : 0.0; /* NaN -> 0: never index outside the table */
  if (!(x >= 0.0)) x = 0.0;
  if (x > x_hi) x = x_hi;
  double y = p * inv_dp;
  y = y > 0.0 ? y : 0.0;
  if (y > y_hi) y = y_hi;
  int ix = (int)x, iy = (int)y;
  double fx = x - (double)ix, fy = y - (double)iy;
  const mjtNum* c = cells + 4 * (iy * (n_e + 1) + ix);
  double v = c[0] + fx * c[1];
  v = v + fy * c[2];
  v = v + (fx * fy) * c[3];
  double dvdx = c[1] + fy * c[3];
  double dvdy = c[2] + fx * c[3];
  double dvdt = moving ? dvdx * (a1 * Ldot) : 0.0;
  double P = (p + p_atm) * 1e3;
  double S, k;
  if (g[1] == 0.0) { /* regulator: the setpoint */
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
  return (num / den) * 1e-3;
}

static void hpam_act_dot(const mjModel* m, mjData* d, int instance) {
  const hpam_instance* s = (const hpam_instance*)d->plugin_data[instance];
  if (!s || s->gas < 0) return;
  const mjtNum* g = m->numeric_data + m->numeric_adr[s->gas];
  for (int i = 0; i < m->nu; i++) {
    if (m->actuator_plugin[i] != instance || m->actuator_trntype[i] != mjTRN_TENDON) continue;
    int adr = m->actuator_actadr[i], oadr = m->actuator_outadr[i];
    d->act_dot[adr] = hpam_gas_rate(g, d->act[adr], hpam_command(m, d, i),
                                    d->actuator_length[oadr], d->actuator_velocity[oadr]);
  }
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
  mjp_registerPlugin(&plugin);
}
