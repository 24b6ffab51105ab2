/* The plant's per-tick exchange with MuJoCo's arrays in C: the truth readout (Plant.truth: the
 * state arrays to the flat NED/FRD buffer whose slices are the TruthState's vectors), the
 * external forces (Plant._apply_external: wind drag and rotor gyroscopic/reaction torques into
 * xfrc_applied) and the motor write (Plant._write_motor_ctrl: ESC commands through the thrust
 * curve into ctrl).
 *
 * Why compiled: Plant.truth is called every PX4 update (4 ms) and was the largest single Python
 * function of the physics wrapper in the profile (benchmarks/profile_sitl.py: 18.4 us per tick
 * profiled, ~12 us unprofiled): three list copies of MjData arrays and ~40 scalar operations
 * before the array is built. Here they read the arrays in place (buffer protocol: no numpy
 * headers needed to build) and write the buffer directly.
 *
 * The same double operations in the same order as the Python readout (built with
 * -ffp-contract=off), so the truth is bit-identical (tests/sitl/physics/test_readout_native.py).
 * Optional: setup.py builds it with optional=True; the plant falls back to the Python readout.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

typedef struct {
    Py_buffer view;
    const double *p;
    Py_ssize_t n;
} dvec;

static int get_vec(PyObject *o, dvec *v, int writable, const char *what) {
    if (PyObject_GetBuffer(o, &v->view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0)) < 0)
        return -1;
    if (v->view.itemsize != 8 || v->view.format == NULL || strcmp(v->view.format, "d") != 0) {
        PyBuffer_Release(&v->view);
        PyErr_Format(PyExc_TypeError, "truth_flat: %s must be a contiguous float64 array", what);
        return -1;
    }
    v->p = (const double *)v->view.buf;
    v->n = v->view.len / 8;
    return 0;
}

/* truth_flat(out, qpos, qvel, qacc, sensordata, act, gimbal, pivot_height_m, accel_adr, touch_adr,
 *            tmax, kw, jq_arm0, jv_arm0, n_joints, payload_qpos, jq_grip) -> (gripper_opening_m, on_ground)
 * Writes the Python readout's ``flat`` list into ``out`` (19 + 2 n_joints + 11 doubles). */
static PyObject *truth_flat(PyObject *self, PyObject *args) {
    PyObject *oo, *oqp, *oqv, *oqa, *osd, *oact;
    int gimbal;
    double pivot, tm, kw;
    Py_ssize_t aa, t0, jq0, jv0, nj, a, jg;
    if (!PyArg_ParseTuple(args, "OOOOOOpdnnddnnnnn", &oo, &oqp, &oqv, &oqa, &osd, &oact, &gimbal, &pivot, &aa, &t0,
                          &tm, &kw, &jq0, &jv0, &nj, &a, &jg))
        return NULL;
    dvec out, qpv, qvv, qav, sdv, actv;
    int got = 0;
    PyObject *result = NULL;
    if (get_vec(oo, &out, 1, "out") < 0) goto done;
    got = 1;
    if (get_vec(oqp, &qpv, 0, "qpos") < 0) goto done;
    got = 2;
    if (get_vec(oqv, &qvv, 0, "qvel") < 0) goto done;
    got = 3;
    if (get_vec(oqa, &qav, 0, "qacc") < 0) goto done;
    got = 4;
    if (get_vec(osd, &sdv, 0, "sensordata") < 0) goto done;
    got = 5;
    if (get_vec(oact, &actv, 0, "act") < 0) goto done;
    got = 6;
    Py_ssize_t need = 19 + 2 * nj + 11;
    if (out.n != need || nj < 0 || aa < 0 || aa + 3 > sdv.n || t0 < 0 || t0 + 4 > sdv.n || actv.n < 4 ||
        jq0 < 0 || jq0 + nj > qpv.n || jv0 < 0 || jv0 + nj > qvv.n || a < 0 || a + 3 > qpv.n || jg < 0 || jg >= qpv.n ||
        qpv.n < 7 || qvv.n < 6 || qav.n < 6) {
        PyErr_SetString(PyExc_ValueError, "truth_flat: an index or size does not fit the arrays");
        goto done;
    }
    const double *qp = qpv.p, *qv = qvv.p, *qa = qav.p, *sd = sdv.p, *act = actv.p;
    double px, py, pz, qw, qx, qy, qz, vx, vy, vz, wx, wy, wz, dwx, dwy, dwz;
    if (gimbal) {
        px = 0.0, py = 0.0, pz = pivot;
        qw = qp[0], qx = qp[1], qy = qp[2], qz = qp[3];
        vx = vy = vz = 0.0;
        wx = qv[0], wy = qv[1], wz = qv[2];
        dwx = qa[0], dwy = qa[1], dwz = qa[2];
    } else {
        px = qp[0], py = qp[1], pz = qp[2], qw = qp[3], qx = qp[4], qy = qp[5], qz = qp[6];
        vx = qv[0], vy = qv[1], vz = qv[2], wx = qv[3], wy = qv[4], wz = qv[5];
        dwx = qa[3], dwy = qa[4], dwz = qa[5];
    }
    double ax = sd[aa], ay = sd[aa + 1], az = sd[aa + 2];
    double c0 = -(qw + qz), c1 = -(qx + qy), c2 = qy - qx, c3 = qz - qw;
    double n = sqrt(c0 * c0 + c1 * c1 + c2 * c2 + c3 * c3);
    if (c0 < 0.0) n = -n;
    double th[4];
    for (int k = 0; k < 4; k++) th[k] = act[k] > 0.0 ? tm * act[k] : 0.0;
    double *f = (double *)out.view.buf;
    Py_ssize_t j = 0;
    f[j++] = py, f[j++] = px, f[j++] = -pz, f[j++] = vy, f[j++] = vx, f[j++] = -vz;
    f[j++] = c0 / n, f[j++] = c1 / n, f[j++] = c2 / n, f[j++] = c3 / n;
    f[j++] = wx, f[j++] = -wy, f[j++] = -wz, f[j++] = dwx, f[j++] = -dwy, f[j++] = -dwz;
    f[j++] = ax, f[j++] = -ay, f[j++] = -az;
    for (Py_ssize_t k = 0; k < nj; k++) f[j++] = qp[jq0 + k];
    for (Py_ssize_t k = 0; k < nj; k++) f[j++] = qv[jv0 + k];
    for (int k = 0; k < 4; k++) f[j++] = kw * sqrt(th[k]);
    for (int k = 0; k < 4; k++) f[j++] = th[k];
    f[j++] = qp[a + 1], f[j++] = qp[a], f[j++] = -qp[a + 2];
    int ground = sd[t0] != 0.0 || sd[t0 + 1] != 0.0 || sd[t0 + 2] != 0.0 || sd[t0 + 3] != 0.0;
    result = Py_BuildValue("(dO)", qp[jg], ground ? Py_True : Py_False);
done:
    if (got >= 6) PyBuffer_Release(&actv.view);
    if (got >= 5) PyBuffer_Release(&sdv.view);
    if (got >= 4) PyBuffer_Release(&qav.view);
    if (got >= 3) PyBuffer_Release(&qvv.view);
    if (got >= 2) PyBuffer_Release(&qpv.view);
    if (got >= 1) PyBuffer_Release(&out.view);
    return result;
}

/* external_forces(xfrc6, wind3, gust3, act, ctrl, qvel, xmat9, kdv, jr, wmax, thrust_scale, rotor_tau_s,
 *                 (s0, s1, s2, s3), va): Plant._apply_external's wind force and rotor torques. */
static PyObject *external_forces(PyObject *self, PyObject *args) {
    PyObject *ox, *ow, *og, *oa, *oc, *oq, *om;
    double kdv, jr, wmax, tscale, tau, sp[4];
    Py_ssize_t va;
    if (!PyArg_ParseTuple(args, "OOOOOOOddddd(dddd)n", &ox, &ow, &og, &oa, &oc, &oq, &om, &kdv, &jr, &wmax, &tscale,
                          &tau, &sp[0], &sp[1], &sp[2], &sp[3], &va))
        return NULL;
    dvec x, w, g, a, c, q, m;
    dvec *all[7] = {&x, &w, &g, &a, &c, &q, &m};
    PyObject *objs[7] = {ox, ow, og, oa, oc, oq, om};
    const char *names[7] = {"xfrc", "wind", "gust", "act", "ctrl", "qvel", "xmat"};
    int got = 0;
    PyObject *result = NULL;
    for (; got < 7; got++)
        if (get_vec(objs[got], all[got], got == 0, names[got]) < 0) goto done;
    if (x.n != 6 || w.n != 3 || g.n != 3 || a.n < 4 || c.n < 4 || m.n != 9 || va < 0 || va + 3 > q.n) {
        PyErr_SetString(PyExc_ValueError, "external_forces: an index or size does not fit the arrays");
        goto done;
    }
    double *f = (double *)x.view.buf;
    const double *wn = w.p, *gn = g.p;
    f[0] = kdv * (wn[1] + gn[1]);
    f[1] = kdv * (wn[0] + gn[0]);
    f[2] = -kdv * (wn[2] + gn[2]);
    if (jr > 0.0) {
        double k = wmax / sqrt(tscale), inv_tau = 1.0 / tau, h = 0.0, hdot = 0.0;
        for (int i = 0; i < 4; i++) {
            double ai = a.p[i], ci = c.p[i];
            double wi = ai > 0.0 ? k * sqrt(ai) : 0.0;
            h += sp[i] * wi;
            hdot += sp[i] * ((ci > 0.0 ? k * sqrt(ci) : 0.0) - wi) * inv_tau;
        }
        double hz = jr * h, hzdot = jr * hdot;
        double wx = q.p[va], wy = q.p[va + 1];
        double tx = -wy * hz, ty = wx * hz, tz = -hzdot;
        const double *r = m.p;
        f[3] = r[0] * tx + r[1] * ty + r[2] * tz;
        f[4] = r[3] * tx + r[4] * ty + r[5] * tz;
        f[5] = r[6] * tx + r[7] * ty + r[8] * tz;
    }
    result = Py_None;
    Py_INCREF(result);
done:
    for (int i = got - 1; i >= 0; i--) PyBuffer_Release(&all[i]->view);
    return result;
}

/* motor_ctrl(ctrl, (u0, u1, u2, u3), armed, curve_a, idle, thrust_scale, (m0, m1, m2, m3)):
 * Plant._write_motor_ctrl's ESC command -> normalized thrust into ctrl[0:4]. */
static PyObject *motor_ctrl(PyObject *self, PyObject *args) {
    PyObject *oc;
    double u[4], ms[4], a, idle, k;
    int armed;
    if (!PyArg_ParseTuple(args, "O(dddd)pddd(dddd)", &oc, &u[0], &u[1], &u[2], &u[3], &armed, &a, &idle, &k, &ms[0],
                          &ms[1], &ms[2], &ms[3]))
        return NULL;
    dvec c;
    if (get_vec(oc, &c, 1, "ctrl") < 0) return NULL;
    if (c.n < 4) {
        PyBuffer_Release(&c.view);
        PyErr_SetString(PyExc_ValueError, "motor_ctrl: ctrl has fewer than 4 entries");
        return NULL;
    }
    double *ctrl = (double *)c.view.buf;
    if (!armed) {
        for (int i = 0; i < 4; i++) ctrl[i] = 0.0;
    } else {
        double span = 1.0 - idle, out[4];
        for (int i = 0; i < 4; i++) {
            double v = (u[i] - idle) / span;
            v = v < 0.0 ? 0.0 : v > 1.0 ? 1.0 : v;
            out[i] = ((1.0 - a) * v + a * v * v) * k * ms[i];
        }
        for (int i = 0; i < 4; i++) ctrl[i] = out[i];
    }
    PyBuffer_Release(&c.view);
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"truth_flat", truth_flat, METH_VARARGS, "Plant.truth's flat NED/FRD buffer from MuJoCo's arrays (see sitl/physics/plant.py)."},
    {"external_forces", external_forces, METH_VARARGS, "Plant._apply_external's wind force and rotor torques into xfrc_applied."},
    {"motor_ctrl", motor_ctrl, METH_VARARGS, "Plant._write_motor_ctrl's thrust curve into ctrl[0:4]."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_readout", "Plant.truth, _apply_external and _write_motor_ctrl on MuJoCo's arrays, compiled.", -1, methods};

PyMODINIT_FUNC PyInit__readout(void) { return PyModule_Create(&module); }
