/* FMI 2.0 co-simulation interface of the exported evcosim FMUs (Linux).
 *
 * Built by evcosim.fmi.export (cc -shared) and shipped as the FMU's
 * binaries/linux64/<modelIdentifier>.so. It forwards every FMI call to the
 * Python slave in the FMU's resources (resources/evcosim_fmu_host.py creates
 * it), through the CPython C API resolved at run time:
 *
 * - the library is not linked against libpython: if the host process already
 *   has a Python (a Python importer, or libpython loaded globally) its API is
 *   used; otherwise the libpython named by $EVCOSIM_LIBPYTHON or by a line of
 *   resources/evcosim_libpython.txt is loaded with RTLD_GLOBAL (so that the
 *   extension modules numpy, numba, ... find its symbols) and initialised;
 * - every call runs on the caller's thread under PyGILState_Ensure, so any
 *   thread may call;
 * - the interpreter is never finalised: finalising one in which numpy, scipy
 *   and numba were loaded, from a library destructor or another thread while
 *   the host exits, corrupts the heap, and a finalised interpreter cannot be
 *   started again in the same process. fmi2FreeInstance releases the
 *   instance's objects only.
 *
 * A Python exception in a call is logged (fmi2Error, category logStatusError)
 * and the call returns fmi2Error. */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;
typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef struct {
    fmi2CallbackLogger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(fmi2ComponentEnvironment, fmi2Status);
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))

/* ---- the part of the CPython API used, resolved with dlsym ---------------- */
typedef void PyObject;
static struct {
    int (*IsInitialized)(void);
    void (*InitializeEx)(int);
    void *(*EvalSaveThread)(void);
    int (*GILEnsure)(void);
    void (*GILRelease)(int);
    PyObject *(*ImportModule)(const char *);
    PyObject *(*GetAttrString)(PyObject *, const char *);
    PyObject *(*CallMethod)(PyObject *, const char *, const char *, ...);
    void (*DecRef)(PyObject *);
    void (*IncRef)(PyObject *);
    PyObject *(*ErrOccurred)(void);
    void (*ErrFetch)(PyObject **, PyObject **, PyObject **);
    PyObject *(*Str)(PyObject *);
    const char *(*AsUTF8)(PyObject *);
    PyObject *(*ListNew)(ssize_t);
    int (*ListSetItem)(PyObject *, ssize_t, PyObject *);
    PyObject *(*ListGetItem)(PyObject *, ssize_t);
    int (*ListInsert)(PyObject *, ssize_t, PyObject *);
    ssize_t (*ListSize)(PyObject *);
    PyObject *(*LongFromLong)(long);
    long (*LongAsLong)(PyObject *);
    PyObject *(*FloatFromDouble)(double);
    double (*FloatAsDouble)(PyObject *);
    PyObject *(*BoolFromLong)(long);
    int (*IsTrue)(PyObject *);
    PyObject *(*UnicodeFromString)(const char *);
    PyObject *(*BytesFromStringAndSize)(const char *, ssize_t);
    char *(*BytesAsString)(PyObject *);
    ssize_t (*BytesSize)(PyObject *);
    PyObject *(*TupleGetItem)(PyObject *, ssize_t);
} py;
static int py_ready = 0;

static const char *SYMBOLS[] = {
    "Py_IsInitialized", "Py_InitializeEx", "PyEval_SaveThread", "PyGILState_Ensure",
    "PyGILState_Release", "PyImport_ImportModule", "PyObject_GetAttrString", "PyObject_CallMethod",
    "Py_DecRef", "Py_IncRef", "PyErr_Occurred", "PyErr_Fetch", "PyObject_Str", "PyUnicode_AsUTF8",
    "PyList_New", "PyList_SetItem", "PyList_GetItem", "PyList_Insert", "PyList_Size",
    "PyLong_FromLong", "PyLong_AsLong", "PyFloat_FromDouble", "PyFloat_AsDouble", "PyBool_FromLong",
    "PyObject_IsTrue", "PyUnicode_FromString", "PyBytes_FromStringAndSize", "PyBytes_AsString",
    "PyBytes_Size", "PyTuple_GetItem"};

static int resolve(void *lib, char *err, size_t n)
{
    void **slot = (void **)&py;
    for (size_t k = 0; k < sizeof SYMBOLS / sizeof *SYMBOLS; k++) {
        slot[k] = dlsym(lib, SYMBOLS[k]);
        if (!slot[k]) {
            snprintf(err, n, "the Python library has no symbol %s", SYMBOLS[k]);
            return -1;
        }
    }
    return 0;
}

/* The Python of the process, or one loaded globally from the candidates. */
static int ensure_python(const char *resources, char *err, size_t n)
{
    if (py_ready) return 0;
    void *self = dlopen(NULL, RTLD_NOW | RTLD_GLOBAL);
    void *lib = (self && dlsym(self, "Py_IsInitialized")) ? self : NULL;
    char tried[2048] = "";
    const char *env = getenv("EVCOSIM_LIBPYTHON");
    if (!lib && env && *env) {
        lib = dlopen(env, RTLD_NOW | RTLD_GLOBAL);
        snprintf(tried, sizeof tried, "%s (EVCOSIM_LIBPYTHON): %s", env, lib ? "" : dlerror());
    }
    if (!lib) {
        char path[4096], line[4096];
        snprintf(path, sizeof path, "%s/evcosim_libpython.txt", resources);
        FILE *f = fopen(path, "r");
        while (f && !lib && fgets(line, sizeof line, f)) {
            line[strcspn(line, "\r\n")] = 0;
            if (!*line || *line == '#') continue;
            lib = dlopen(line, RTLD_NOW | RTLD_GLOBAL);
            if (!lib) {
                size_t used = strlen(tried);
                snprintf(tried + used, sizeof tried - used, "%s%s", used ? "; " : "", dlerror());
            }
        }
        if (f) fclose(f);
    }
    if (!lib) {
        snprintf(err, n, "no Python library could be loaded (set EVCOSIM_LIBPYTHON to a "
                 "libpython3.so of a Python with numpy, numba and scikit-sundae): %s", tried);
        return -1;
    }
    if (resolve(lib, err, n)) return -1;
    if (!py.IsInitialized()) {
        py.InitializeEx(0);     /* no signal handlers: the host keeps its own */
        py.EvalSaveThread();    /* release the GIL; every call takes it with PyGILState_Ensure */
    }
    py_ready = 1;
    return 0;
}

/* ---- an instance ---------------------------------------------------------- */
typedef struct {
    PyObject *host;       /* the module evcosim_fmu_host */
    PyObject *slave;      /* the Python slave */
    PyObject *strings;    /* the last fmi2GetString result (keeps its buffers alive) */
    fmi2CallbackFunctions cb;
    char *name;
    char *resources;
    int visible, logging;
} Instance;

static void log_msg(Instance *c, fmi2Status st, const char *cat, const char *msg)
{
    if (!c->cb.logger || !(c->logging || st >= fmi2Warning) || !msg) return;
    /* the message is the logger's format string: '%' doubled, no arguments */
    size_t n = strlen(msg), k = 0;
    char *fmt = malloc(2 * n + 1);
    if (!fmt) return;
    for (size_t i = 0; i < n; i++) {
        if (msg[i] == '%') fmt[k++] = '%';
        fmt[k++] = msg[i];
    }
    fmt[k] = 0;
    c->cb.logger(c->cb.componentEnvironment, c->name, st, cat ? cat : "", fmt);
    free(fmt);
}

/* Forward the slave's queued log messages; with the GIL held. */
static void drain(Instance *c)
{
    if (!c->slave) return;
    PyObject *q = py.CallMethod(c->host, "drain", "(O)", c->slave);
    if (!q) { PyObject *a, *b, *t; py.ErrFetch(&a, &b, &t); return; }
    for (ssize_t k = 0, n = py.ListSize(q); k < n; k++) {
        PyObject *item = py.ListGetItem(q, k);
        log_msg(c, (fmi2Status)py.LongAsLong(py.TupleGetItem(item, 0)),
                py.AsUTF8(py.TupleGetItem(item, 1)), py.AsUTF8(py.TupleGetItem(item, 2)));
    }
    py.DecRef(q);
}

/* The pending Python exception as an fmi2Error message; with the GIL held. */
static fmi2Status failed(Instance *c, const char *what)
{
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    py.ErrFetch(&type, &value, &tb);
    PyObject *s = value ? py.Str(value) : NULL;
    const char *text = s ? py.AsUTF8(s) : NULL;
    char msg[4096];
    snprintf(msg, sizeof msg, "%s: %s", what, text ? text : "unknown Python error");
    if (!text) { PyObject *a, *b, *t; py.ErrFetch(&a, &b, &t); }
    drain(c);
    log_msg(c, fmi2Error, "logStatusError", msg);
    if (s) py.DecRef(s);
    if (type) py.DecRef(type);
    if (value) py.DecRef(value);
    if (tb) py.DecRef(tb);
    return fmi2Error;
}

/* The result of a slave method: fmi2OK (released) or the error. */
static fmi2Status done(Instance *c, PyObject *r, const char *what)
{
    if (!r) return failed(c, what);
    py.DecRef(r);
    drain(c);
    return fmi2OK;
}

static PyObject *vr_list(const fmi2ValueReference vr[], size_t n)
{
    PyObject *l = py.ListNew((ssize_t)n);
    for (size_t k = 0; k < n; k++) py.ListSetItem(l, (ssize_t)k, py.LongFromLong((long)vr[k]));
    return l;
}

/* (a Python host that is shutting down may free its FMUs after finalising) */
#define ENTER(c) Instance *c = (Instance *)comp; \
    if (!c || !c->slave || !py.IsInitialized()) return fmi2Error; \
    int gil_ = py.GILEnsure(); fmi2Status st_ = fmi2OK;
#define LEAVE py.GILRelease(gil_); return st_;

static char *copy(const char *s) { char *d = malloc(strlen(s) + 1); strcpy(d, s); return d; }

/* file:///a/b%20c, file:/a/b or a plain path -> /a/b c */
static char *uri_path(const char *uri)
{
    const char *p = uri;
    if (!strncmp(p, "file://", 7)) {
        p += 7;
        if (!strncmp(p, "localhost/", 10)) p += 9;
    } else if (!strncmp(p, "file:", 5)) p += 5;
    char *out = malloc(strlen(p) + 1), *o = out;
    for (; *p; p++) {
        if (*p == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            *o++ = (char)strtol(hex, NULL, 16);
            p += 2;
        } else *o++ = *p;
    }
    *o = 0;
    size_t len = strlen(out);
    while (len > 1 && out[len - 1] == '/') out[--len] = 0;
    return out;
}

static void release(Instance *c)
{
    if (py_ready && py.IsInitialized() && (c->slave || c->host || c->strings)) {
        int g = py.GILEnsure();
        if (c->strings) py.DecRef(c->strings);
        if (c->slave) py.DecRef(c->slave);
        if (c->host) py.DecRef(c->host);
        py.GILRelease(g);
    }
    free(c->name);
    free(c->resources);
    free(c);
}

EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                     fmi2String resources, const fmi2CallbackFunctions *cb,
                                     fmi2Boolean visible, fmi2Boolean logging)
{
    (void)guid;
    Instance *c = calloc(1, sizeof *c);
    if (cb) c->cb = *cb;
    c->name = copy(name ? name : "");
    c->visible = visible;
    c->logging = logging;
    if (type != fmi2CoSimulation) {
        log_msg(c, fmi2Error, "logStatusError", "this FMU supports co-simulation only");
        release(c);
        return NULL;
    }
    if (!resources) {
        log_msg(c, fmi2Error, "logStatusError", "no fmuResourceLocation given");
        release(c);
        return NULL;
    }
    c->resources = uri_path(resources);
    char err[4096];
    if (ensure_python(c->resources, err, sizeof err)) {
        log_msg(c, fmi2Fatal, "logStatusFatal", err);
        release(c);
        return NULL;
    }
    int g = py.GILEnsure();
    int ok = 0;
    PyObject *sys = py.ImportModule("sys");
    PyObject *path = sys ? py.GetAttrString(sys, "path") : NULL;
    if (path) {
        PyObject *res = py.UnicodeFromString(c->resources);
        py.ListInsert(path, 0, res);    /* the host module is found in the resources */
        py.DecRef(res);
        c->host = py.ImportModule("evcosim_fmu_host");
        if (c->host) {
            c->slave = py.CallMethod(c->host, "instantiate", "(ssi)", c->resources, c->name, visible);
            ok = c->slave != NULL;
        }
    }
    if (!ok) failed(c, "fmi2Instantiate");
    else drain(c);
    if (path) py.DecRef(path);
    if (sys) py.DecRef(sys);
    py.GILRelease(g);
    if (!ok) { release(c); return NULL; }
    return c;
}

EXPORT void fmi2FreeInstance(fmi2Component comp)
{
    if (comp) release((Instance *)comp);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component comp, fmi2Boolean on, size_t n, const fmi2String cats[])
{
    (void)n; (void)cats;
    if (!comp) return fmi2Error;
    ((Instance *)comp)->logging = on;
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component comp, fmi2Boolean tol_defined, fmi2Real tol,
                                      fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop)
{
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ENTER(c)
    st_ = done(c, py.CallMethod(c->slave, "setup_experiment", "(d)", start), "fmi2SetupExperiment");
    LEAVE
}

#define SIMPLE(fn, method)                                                      \
    EXPORT fmi2Status fn(fmi2Component comp)                                    \
    {                                                                           \
        ENTER(c)                                                                \
        st_ = done(c, py.CallMethod(c->slave, method, NULL), #fn);              \
        LEAVE                                                                   \
    }
SIMPLE(fmi2EnterInitializationMode, "enter_initialization_mode")
SIMPLE(fmi2ExitInitializationMode, "exit_initialization_mode")
SIMPLE(fmi2Terminate, "terminate")

EXPORT fmi2Status fmi2Reset(fmi2Component comp)
{
    ENTER(c)
    PyObject *fresh = py.CallMethod(c->host, "instantiate", "(ssi)", c->resources, c->name, c->visible);
    if (!fresh) st_ = failed(c, "fmi2Reset");
    else { py.DecRef(c->slave); c->slave = fresh; drain(c); }
    LEAVE
}

/* get_<kind>(vrs) -> list; set_<kind>(vrs, values) */
#define GETTER(fn, T, method, convert)                                          \
    EXPORT fmi2Status fn(fmi2Component comp, const fmi2ValueReference vr[], size_t n, T v[]) \
    {                                                                           \
        ENTER(c)                                                                \
        if (n == 0) { LEAVE }                                                   \
        PyObject *l = vr_list(vr, n);                                           \
        PyObject *r = py.CallMethod(c->slave, method, "(O)", l);                \
        py.DecRef(l);                                                           \
        if (!r) st_ = failed(c, #fn);                                           \
        else {                                                                  \
            for (size_t k = 0; k < n; k++) { PyObject *x = py.ListGetItem(r, (ssize_t)k); v[k] = convert; } \
            if (py.ErrOccurred()) st_ = failed(c, #fn);                         \
            py.DecRef(r);                                                       \
            if (st_ == fmi2OK) drain(c);                                        \
        }                                                                       \
        LEAVE                                                                   \
    }
GETTER(fmi2GetReal, fmi2Real, "get_real", py.FloatAsDouble(x))
GETTER(fmi2GetInteger, fmi2Integer, "get_integer", (fmi2Integer)py.LongAsLong(x))
GETTER(fmi2GetBoolean, fmi2Boolean, "get_boolean", py.IsTrue(x))

#define SETTER(fn, T, method, convert)                                          \
    EXPORT fmi2Status fn(fmi2Component comp, const fmi2ValueReference vr[], size_t n, const T v[]) \
    {                                                                           \
        ENTER(c)                                                                \
        if (n == 0) { LEAVE }                                                   \
        PyObject *l = vr_list(vr, n), *vals = py.ListNew((ssize_t)n);           \
        for (size_t k = 0; k < n; k++) py.ListSetItem(vals, (ssize_t)k, convert); \
        st_ = done(c, py.CallMethod(c->slave, method, "(OO)", l, vals), #fn);   \
        py.DecRef(l);                                                           \
        py.DecRef(vals);                                                        \
        LEAVE                                                                   \
    }
SETTER(fmi2SetReal, fmi2Real, "set_real", py.FloatFromDouble(v[k]))
SETTER(fmi2SetInteger, fmi2Integer, "set_integer", py.LongFromLong(v[k]))
SETTER(fmi2SetBoolean, fmi2Boolean, "set_boolean", py.BoolFromLong(v[k]))
SETTER(fmi2SetString, fmi2String, "set_string", py.UnicodeFromString(v[k]))

EXPORT fmi2Status fmi2GetString(fmi2Component comp, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{
    ENTER(c)
    if (n == 0) { LEAVE }
    PyObject *l = vr_list(vr, n);
    PyObject *r = py.CallMethod(c->slave, "get_string", "(O)", l);
    py.DecRef(l);
    if (!r) st_ = failed(c, "fmi2GetString");
    else {
        if (c->strings) py.DecRef(c->strings);
        c->strings = r;        /* the UTF-8 buffers live as long as the list */
        for (size_t k = 0; k < n; k++) v[k] = py.AsUTF8(py.ListGetItem(r, (ssize_t)k));
        if (py.ErrOccurred()) st_ = failed(c, "fmi2GetString");
        else drain(c);
    }
    LEAVE
}

EXPORT fmi2Status fmi2DoStep(fmi2Component comp, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    (void)no_prior;
    ENTER(c)
    PyObject *r = py.CallMethod(c->slave, "do_step", "(dd)", t, h);
    if (!r) st_ = failed(c, "fmi2DoStep");
    else {
        st_ = py.IsTrue(r) ? fmi2OK : fmi2Error;   /* the slave logged why */
        py.DecRef(r);
        drain(c);
    }
    LEAVE
}

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    ENTER(c)
    PyObject *r = py.CallMethod(c->slave, "_get_fmu_state", NULL);
    if (!r) st_ = failed(c, "fmi2GetFMUstate");
    else { *state = r; drain(c); }    /* the reference is the state's; fmi2FreeFMUstate drops it */
    LEAVE
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component comp, fmi2FMUstate state)
{
    ENTER(c)
    if (!state) { log_msg(c, fmi2Error, "logStatusError", "fmi2SetFMUstate: no state"); st_ = fmi2Error; LEAVE }
    st_ = done(c, py.CallMethod(c->slave, "_set_fmu_state", "(O)", (PyObject *)state), "fmi2SetFMUstate");
    LEAVE
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component comp, fmi2FMUstate *state)
{
    ENTER(c)
    if (state && *state) { py.DecRef((PyObject *)*state); *state = NULL; }
    LEAVE
}

static PyObject *state_bytes(Instance *c, fmi2FMUstate state)
{
    return py.CallMethod(c->slave, "_fmu_state_to_bytes", "(O)", (PyObject *)state);
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component comp, fmi2FMUstate state, size_t *size)
{
    ENTER(c)
    PyObject *b = state_bytes(c, state);
    if (!b) st_ = failed(c, "fmi2SerializedFMUstateSize");
    else { *size = (size_t)py.BytesSize(b); py.DecRef(b); drain(c); }
    LEAVE
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component comp, fmi2FMUstate state, fmi2Byte out[], size_t size)
{
    ENTER(c)
    PyObject *b = state_bytes(c, state);
    if (!b) st_ = failed(c, "fmi2SerializeFMUstate");
    else {
        size_t n = (size_t)py.BytesSize(b);
        if (n > size) {
            log_msg(c, fmi2Error, "logStatusError", "fmi2SerializeFMUstate: buffer too small");
            st_ = fmi2Error;
        } else memcpy(out, py.BytesAsString(b), n);
        py.DecRef(b);
        drain(c);
    }
    LEAVE
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component comp, const fmi2Byte in[], size_t size,
                                          fmi2FMUstate *state)
{
    ENTER(c)
    PyObject *b = py.BytesFromStringAndSize(in, (ssize_t)size);
    PyObject *r = b ? py.CallMethod(c->slave, "_fmu_state_from_bytes", "(O)", b) : NULL;
    if (b) py.DecRef(b);
    if (!r) st_ = failed(c, "fmi2DeSerializeFMUstate");
    else { *state = r; drain(c); }
    LEAVE
}

/* what the model description declares unsupported */
static fmi2Status unsupported(fmi2Component comp, const char *what)
{
    Instance *c = (Instance *)comp;
    char msg[256];
    snprintf(msg, sizeof msg, "%s is not supported by this FMU", what);
    if (c) log_msg(c, fmi2Error, "logStatusError", msg);
    return fmi2Error;
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz,
                                               const fmi2Real dv[], fmi2Real dz[])
{ (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return unsupported(c, "fmi2GetDirectionalDerivative"); }
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real v[])
{ (void)vr; (void)n; (void)order; (void)v; return unsupported(c, "fmi2SetRealInputDerivatives"); }
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real v[])
{ (void)vr; (void)n; (void)order; (void)v; return unsupported(c, "fmi2GetRealOutputDerivatives"); }
EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "fmi2CancelStep"); }
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v)
{ (void)k; (void)v; return unsupported(c, "fmi2GetStatus"); }
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v)
{ (void)k; (void)v; return unsupported(c, "fmi2GetRealStatus"); }
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v)
{ (void)k; (void)v; return unsupported(c, "fmi2GetIntegerStatus"); }
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v)
{ (void)k; (void)v; return unsupported(c, "fmi2GetBooleanStatus"); }
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v)
{ (void)k; (void)v; return unsupported(c, "fmi2GetStringStatus"); }
