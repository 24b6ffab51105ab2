/* The emulated servos' firmware step (sitl.servo.device.EmulatedServo.step) for a whole bus, in C.
 *
 * Why compiled: the four servo emulators' step (firmware step, position PID, thermal model, the
 * bus's list comprehension) were ~13 % of the profiled SITL tick (benchmarks/profile_sitl.py):
 * about 60 attribute reads and writes and a dozen float operations per servo, four servos every
 * 4 ms, all interpreter overhead. A numpy bank over 4-element arrays was measured slower.
 *
 * What it computes: exactly EmulatedServo.step, reading and writing the same instance attributes,
 * with the same double operations in the same order (built with -ffp-contract=off so that no
 * multiply-add is fused), so a flight is bit-identical with or without it
 * (tests/sitl/servo/test_firmware_native.py). Only the common paths are here: torque on in the
 * position modes (3, 4) and PWM mode (16), and torque off. Everything else is Python's, called
 * from here at the point the Python step calls it (the other modes' _control, a profile's _profile,
 * _overload, _voltage_check, _hardware_fault on overheating), or the whole step is Python's
 * (non-finite joint state: it raises; the first step after boot; a Bus Watchdog that expires now).
 * No state lives here: the Python object stays the one source of truth.
 *
 * Optional: setup.py builds it with optional=True; sitl.servo.bus falls back to the Python loop
 * when it is missing (or UAMCTL_SITL_NATIVE=0).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

/* constants, set by configure() from uamctl.dynamixel.control_table (one source) */
static double CENTER_TICK = 2048.0;
static double RAD_PER_TICK = 0.0;
static double WATCHDOG_S_PER_TICK = 0.0;
static long HW_OVERHEATING = 0;
static long MODE_POSITION = 3, MODE_EXTENDED_POSITION = 4, MODE_PWM = 16;
static int configured = 0;

enum {
    A_JOINT_POS, A_JOINT_VEL, A_LAST_STEP, A_BOOT, A_WD_TICKS, A_WD_ERROR, A_LAST_INSTR, A_REVERSE,
    A_KE_N, A_MEM, A_MODE, A_HOMING, A_PROF_VEL, A_PROF_ACC, A_GOAL_POS, A_TRAJ_POS, A_TRAJ_VEL,
    A_KPP, A_KPI, A_KPD, A_KFF1, A_KFF2, A_INTEGRAL, A_GOAL_PWM, A_PWM_LIMIT, A_VOLT_PER_PWM,
    A_PWM_OUT, A_RESISTANCE, A_CURRENT, A_TEMPERATURE, A_CONFIG, A_AMBIENT, A_RTH, A_CTH, A_TEMP_LIMIT,
    A_OVERLOAD_A, A_OVERLOAD_S, A_SUPPLY_OK, A_VOLTAGE, M_STEP, M_CONTROL, M_PROFILE, M_OVERLOAD,
    M_VOLTAGE_CHECK, M_HW_FAULT, N_NAMES
};
static const char *NAME_STR[N_NAMES] = {
    "joint_pos_rad", "joint_vel_rad_s", "_last_step_s", "_boot_s", "_watchdog_ticks", "_watchdog_error",
    "_last_instruction_s", "_reverse", "_ke_n", "mem", "_mode", "_homing", "_prof_vel", "_prof_acc",
    "_goal_pos", "_traj_pos", "_traj_vel", "_kpp", "_kpi", "_kpd", "_kff1", "_kff2", "_integral",
    "_goal_pwm", "_pwm_limit", "_volt_per_pwm", "_pwm_out", "_resistance_ohm", "current_a",
    "temperature_c", "config", "ambient_c", "thermal_resistance_k_w", "thermal_capacity_j_k",
    "_temp_limit", "_overload_torque_a", "_overload_s", "_supply_in_limits", "voltage_v", "step",
    "_control", "_profile", "_overload", "_voltage_check", "_hardware_fault",
};
static PyObject *NAME[N_NAMES];

/* The servo's attributes are read and written in its instance __dict__ (all of them are plain
 * instance attributes, none a property): a dict lookup with an interned name, not the generic
 * attribute protocol. The config's fields (a slotted dataclass) go through getattr. */
static PyObject *lookup(PyObject *o, int k) {
    if (PyDict_Check(o)) {
        PyObject *v = PyDict_GetItemWithError(o, NAME[k]);
        if (v == NULL) {
            if (!PyErr_Occurred()) PyErr_SetObject(PyExc_AttributeError, NAME[k]);
            return NULL;
        }
        Py_INCREF(v);
        return v;
    }
    return PyObject_GetAttr(o, NAME[k]);
}

/* Read attribute k (a Python int or float) as a double; -1 and an exception on failure. */
static int get_d(PyObject *o, int k, double *out) {
    PyObject *v = lookup(o, k);
    if (v == NULL) return -1;
    double d = PyFloat_CheckExact(v) ? PyFloat_AS_DOUBLE(v) : PyFloat_AsDouble(v);
    Py_DECREF(v);
    if (d == -1.0 && PyErr_Occurred()) return -1;
    *out = d;
    return 0;
}

static int get_l(PyObject *o, int k, long *out) {
    PyObject *v = lookup(o, k);
    if (v == NULL) return -1;
    long x = PyLong_AsLong(v);
    Py_DECREF(v);
    if (x == -1 && PyErr_Occurred()) return -1;
    *out = x;
    return 0;
}

static int get_truth(PyObject *o, int k, int *out) {
    PyObject *v = lookup(o, k);
    if (v == NULL) return -1;
    int t = PyObject_IsTrue(v);
    Py_DECREF(v);
    if (t < 0) return -1;
    *out = t;
    return 0;
}

/* 1 if attribute k is None, 0 if not, -1 on error */
static int is_none(PyObject *o, int k) {
    PyObject *v = lookup(o, k);
    if (v == NULL) return -1;
    int r = (v == Py_None);
    Py_DECREF(v);
    return r;
}

static int set_d(PyObject *o, int k, double d) {
    PyObject *v = PyFloat_FromDouble(d);
    if (v == NULL) return -1;
    int r = PyDict_Check(o) ? PyDict_SetItem(o, NAME[k], v) : PyObject_SetAttr(o, NAME[k], v);
    Py_DECREF(v);
    return r;
}

/* Call method k of o with a float argument (or two); the result as a double (*out may be NULL). */
static int call_d(PyObject *o, int k, double *out, int nargs, double a, double b) {
    PyObject *fa = PyFloat_FromDouble(a), *fb = nargs > 1 ? PyFloat_FromDouble(b) : NULL;
    if (fa == NULL || (nargs > 1 && fb == NULL)) {
        Py_XDECREF(fa);
        Py_XDECREF(fb);
        return -1;
    }
    PyObject *r = nargs > 1 ? PyObject_CallMethodObjArgs(o, NAME[k], fa, fb, NULL)
                            : PyObject_CallMethodObjArgs(o, NAME[k], fa, NULL);
    Py_DECREF(fa);
    Py_XDECREF(fb);
    if (r == NULL) return -1;
    if (out != NULL) {
        double d = PyFloat_AsDouble(r);
        if (d == -1.0 && PyErr_Occurred()) {
            Py_DECREF(r);
            return -1;
        }
        *out = d;
    }
    Py_DECREF(r);
    return 0;
}

/* Python's min(a, b) and max(a, b) for floats: the first argument unless the second is smaller
 * (larger), so a NaN second argument gives the first. */
static inline double py_min(double a, double b) { return b < a ? b : a; }
static inline double py_max(double a, double b) { return b > a ? b : a; }

/* The Python step's result for one servo: 1 = done in C (*v_out set), 0 = not handled (nothing
 * was changed; the caller runs the Python step), -1 = an exception. */
static int fast_step(PyObject *dev, PyObject *D, double q_in, double qd_in, double now, double *v_out) {
    if (!(isfinite(q_in) && isfinite(qd_in))) return 0;   /* Python raises the ValueError */
    int r;
    if ((r = is_none(D, A_LAST_STEP)) != 0) return r < 0 ? -1 : 0;   /* first step: Python's */
    if ((r = is_none(D, A_BOOT)) != 0) return r < 0 ? -1 : 0;
    double last_step;
    long wd_ticks;
    if (get_d(D, A_LAST_STEP, &last_step) || get_l(D, A_WD_TICKS, &wd_ticks)) return -1;
    PyObject *mem = lookup(D, A_MEM);
    if (mem == NULL) return -1;
    if (!PyByteArray_Check(mem) || PyByteArray_GET_SIZE(mem) <= 64) {
        Py_DECREF(mem);
        return 0;
    }
    int torque_on = ((unsigned char *)PyByteArray_AS_STRING(mem))[64] == 1;
    Py_DECREF(mem);
    if (wd_ticks > 0) {
        /* _check_watchdog's test, read only; if it fires now the whole step is Python's */
        int wd_error;
        if (get_truth(D, A_WD_ERROR, &wd_error)) return -1;
        if (!wd_error && torque_on) {
            if ((r = is_none(D, A_LAST_INSTR)) < 0) return -1;
            if (!r) {
                double last_instr;
                if (get_d(D, A_LAST_INSTR, &last_instr)) return -1;
                if (now - last_instr > (double)wd_ticks * WATCHDOG_S_PER_TICK) return 0;
            }
        }
    }
    /* from here on the step is this one's: the same writes in the same order as the Python step */
    if (set_d(D, A_JOINT_POS, q_in) || set_d(D, A_JOINT_VEL, qd_in)) return -1;
    double dt = now - last_step;
    if (dt < 0.0) dt = 0.0;
    if (set_d(D, A_LAST_STEP, now)) return -1;
    int reverse;
    double ke_n, homing;
    if (get_truth(D, A_REVERSE, &reverse) || get_d(D, A_KE_N, &ke_n) || get_d(D, A_HOMING, &homing)) return -1;
    double qd_motor = reverse ? -qd_in : qd_in;
    double emf = ke_n * qd_motor;
    double v_motor;
    if (torque_on) {
        long mode;
        double pwm, volt_per_pwm;
        if (get_l(D, A_MODE, &mode) || get_d(D, A_VOLT_PER_PWM, &volt_per_pwm)) return -1;
        if (mode == MODE_POSITION || mode == MODE_EXTENDED_POSITION) {
            /* _position_pid(dt) */
            double dt_ms = dt * 1000.0;
            double q = reverse ? -q_in : q_in, v = reverse ? -qd_in : qd_in;
            double present = CENTER_TICK + q / RAD_PER_TICK + homing;
            double prof_vel, prof_acc, traj_pos, traj_vel, acc_ff;
            if (get_d(D, A_PROF_VEL, &prof_vel) || get_d(D, A_PROF_ACC, &prof_acc)) return -1;
            if (prof_vel == 0.0 && prof_acc == 0.0) {
                double goal;
                if (get_d(D, A_GOAL_POS, &goal)) return -1;
                traj_pos = goal;
                traj_vel = 0.0;
                if (set_d(D, A_TRAJ_POS, traj_pos) || set_d(D, A_TRAJ_VEL, traj_vel)) return -1;
                acc_ff = 0.0;
            } else {
                if (call_d(dev, M_PROFILE, &acc_ff, 1, dt, 0.0)) return -1;
                if (get_d(D, A_TRAJ_POS, &traj_pos) || get_d(D, A_TRAJ_VEL, &traj_vel)) return -1;
            }
            double kpp, kpi, kpd, kff1, kff2, integral, goal_pwm, pwm_limit;
            if (get_d(D, A_KPP, &kpp) || get_d(D, A_KPI, &kpi) || get_d(D, A_KPD, &kpd) ||
                get_d(D, A_KFF1, &kff1) || get_d(D, A_KFF2, &kff2) || get_d(D, A_INTEGRAL, &integral) ||
                get_d(D, A_GOAL_PWM, &goal_pwm) || get_d(D, A_PWM_LIMIT, &pwm_limit))
                return -1;
            double err = traj_pos - nearbyint(present);   /* round(): half to even, as Python's */
            double derr_ms = (traj_vel - v / RAD_PER_TICK) / 1000.0;
            pwm = kpp * err + kpi * integral + kpd * derr_ms;
            pwm += kff1 * traj_vel / 1000.0 + kff2 * acc_ff / 1e6;
            double limit = py_min(fabs(goal_pwm), pwm_limit);
            if (fabs(pwm) < limit) {
                if (set_d(D, A_INTEGRAL, integral + err * dt_ms)) return -1;
            }
            pwm = py_max(-limit, py_min(limit, pwm));
        } else if (mode == MODE_PWM) {
            /* _control(): float(max(-PWM Limit, min(PWM Limit, Goal PWM))) */
            double goal_pwm, pwm_limit;
            if (get_d(D, A_GOAL_PWM, &goal_pwm) || get_d(D, A_PWM_LIMIT, &pwm_limit)) return -1;
            pwm = py_max(-pwm_limit, py_min(pwm_limit, goal_pwm));
        } else {
            if (call_d(dev, M_CONTROL, &pwm, 2, dt, emf)) return -1;
        }
        v_motor = pwm * volt_per_pwm;
        if (set_d(D, A_PWM_OUT, pwm)) return -1;
    } else {
        double q = reverse ? -q_in : q_in;
        if (set_d(D, A_PWM_OUT, 0.0) || set_d(D, A_INTEGRAL, 0.0) ||
            set_d(D, A_TRAJ_POS, CENTER_TICK + q / RAD_PER_TICK + homing) || set_d(D, A_TRAJ_VEL, 0.0))
            return -1;
        v_motor = emf;
    }
    double resistance;
    if (get_d(D, A_RESISTANCE, &resistance)) return -1;
    double i = (v_motor - emf) / resistance;
    if (set_d(D, A_CURRENT, i)) return -1;
    /* _thermal(i, dt) */
    {
        PyObject *cfg = lookup(D, A_CONFIG);
        if (cfg == NULL) return -1;
        double ambient, rth, cth, temp, temp_limit;
        int bad = get_d(cfg, A_AMBIENT, &ambient) || get_d(cfg, A_RTH, &rth) || get_d(cfg, A_CTH, &cth);
        Py_DECREF(cfg);
        if (bad || get_d(D, A_TEMPERATURE, &temp) || get_d(D, A_TEMP_LIMIT, &temp_limit)) return -1;
        double p = i * i * resistance;
        temp = temp + dt * (p - (temp - ambient) / rth) / cth;
        if (set_d(D, A_TEMPERATURE, temp)) return -1;
        if (nearbyint(temp) >= temp_limit) {
            PyObject *bit = PyLong_FromLong(HW_OVERHEATING);
            if (bit == NULL) return -1;
            PyObject *res = PyObject_CallMethodObjArgs(dev, NAME[M_HW_FAULT], bit, NULL);
            Py_DECREF(bit);
            if (res == NULL) return -1;
            Py_DECREF(res);
        }
    }
    double overload_a, overload_s;
    if (get_d(D, A_OVERLOAD_A, &overload_a) || get_d(D, A_OVERLOAD_S, &overload_s)) return -1;
    if (i >= overload_a || -i >= overload_a || overload_s != 0.0) {
        if (call_d(dev, M_OVERLOAD, NULL, 2, i, dt)) return -1;
    }
    int supply_ok;
    if (get_truth(D, A_SUPPLY_OK, &supply_ok)) return -1;
    if (!supply_ok) {
        PyObject *res = PyObject_CallMethodObjArgs(dev, NAME[M_VOLTAGE_CHECK], NULL);
        if (res == NULL) return -1;
        Py_DECREF(res);
    }
    double v_joint = reverse ? -v_motor : v_motor;
    if (set_d(D, A_VOLTAGE, v_joint)) return -1;
    *v_out = v_joint;
    return 1;
}

static PyObject *step_servos(PyObject *self, PyObject *args) {
    PyObject *devs, *qs, *qds;
    double now;
    if (!PyArg_ParseTuple(args, "O!O!O!d", &PyList_Type, &devs, &PyList_Type, &qs, &PyList_Type, &qds, &now))
        return NULL;
    if (!configured) {
        PyErr_SetString(PyExc_RuntimeError, "sitl.servo._firmware: configure() was not called");
        return NULL;
    }
    Py_ssize_t n = PyList_GET_SIZE(devs);
    if (PyList_GET_SIZE(qs) != n || PyList_GET_SIZE(qds) != n) {
        PyErr_SetString(PyExc_ValueError, "step_servos: need one joint angle and speed per servo");
        return NULL;
    }
    PyObject *out = PyList_New(n);
    if (out == NULL) return NULL;
    for (Py_ssize_t k = 0; k < n; k++) {
        PyObject *dev = PyList_GET_ITEM(devs, k), *qo = PyList_GET_ITEM(qs, k), *qdo = PyList_GET_ITEM(qds, k);
        double q = PyFloat_AsDouble(qo), qd = PyFloat_AsDouble(qdo), v = 0.0;
        if (PyErr_Occurred()) goto fail;
        PyObject *D = PyObject_GenericGetDict(dev, NULL);   /* new reference */
        if (D == NULL) goto fail;
        int r = fast_step(dev, D, q, qd, now, &v);
        Py_DECREF(D);
        if (r < 0) goto fail;
        PyObject *vo;
        if (r == 1) {
            vo = PyFloat_FromDouble(v);
        } else {
            PyObject *nowo = PyFloat_FromDouble(now);
            if (nowo == NULL) goto fail;
            vo = PyObject_CallMethodObjArgs(dev, NAME[M_STEP], qo, qdo, nowo, NULL);
            Py_DECREF(nowo);
        }
        if (vo == NULL) goto fail;
        PyList_SET_ITEM(out, k, vo);
    }
    return out;
fail:
    Py_DECREF(out);
    return NULL;
}

static PyObject *configure(PyObject *self, PyObject *args, PyObject *kw) {
    static char *kwlist[] = {"center_tick", "rad_per_tick", "watchdog_s_per_tick", "hw_overheating",
                             "mode_position", "mode_extended_position", "mode_pwm", NULL};
    if (!PyArg_ParseTupleAndKeywords(args, kw, "dddllll", kwlist, &CENTER_TICK, &RAD_PER_TICK,
                                     &WATCHDOG_S_PER_TICK, &HW_OVERHEATING, &MODE_POSITION,
                                     &MODE_EXTENDED_POSITION, &MODE_PWM))
        return NULL;
    configured = 1;
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"step_servos", step_servos, METH_VARARGS,
     "step_servos(devices, q_rad, qd_rad_s, now_s) -> list of terminal volts: EmulatedServo.step for each "
     "(lists of equal length)."},
    {"configure", (PyCFunction)(void (*)(void))configure, METH_VARARGS | METH_KEYWORDS,
     "Set the control-table constants (uamctl.dynamixel.control_table) the step uses."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_firmware",
                                    "EmulatedServo.step for a bus of servos, compiled (see sitl/servo/bus.py).",
                                    -1, methods};

PyMODINIT_FUNC PyInit__firmware(void) {
    for (int k = 0; k < N_NAMES; k++) {
        NAME[k] = PyUnicode_InternFromString(NAME_STR[k]);
        if (NAME[k] == NULL) return NULL;
    }
    return PyModule_Create(&module);
}
