/* A minimal FMI 2.0 co-simulation host in C (no Python of its own), used by
 * test_fmi_hosts.py to load, step and free an exported FMU the way a C
 * importer does.
 *
 *   fmi_c_host UNZIPDIR MODEL_IDENTIFIER GUID H N_STEPS "vr=value,..." "vr,vr,..." [RUNS]
 *
 * Sets the inputs (held constant), steps N_STEPS times with step H and prints,
 * for t = 0 and after every step, one line "t v1 v2 ..." of the outputs (%.17g);
 * RUNS times (default 1), each with a new instance freed at its end, in one
 * process. Exit status 0 only if every call returned fmi2OK, every instance was
 * freed and the library closed; otherwise a message on stderr and status 1
 * (library) or 2 (call). */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    fprintf(stderr, "[%s %d %s] %s\n", name, (int)status, category ? category : "", message);
}

#define LOAD(T, name)                                                   \
    T name = (T)dlsym(lib, #name);                                      \
    if (!name) { fprintf(stderr, "no symbol %s\n", #name); return 1; }
#define CHECK(call)                                                     \
    if ((call) != fmi2OK) { fprintf(stderr, "%s failed\n", #call); return 2; }

int main(int argc, char **argv)
{
    if (argc != 8 && argc != 9) {
        fprintf(stderr, "usage: %s DIR ID GUID H N 'vr=v,...' 'vr,...' [RUNS]\n", argv[0]);
        return 1;
    }
    const char *dir = argv[1], *id = argv[2], *guid = argv[3];
    double H = atof(argv[4]);
    int n = atoi(argv[5]), runs = argc == 9 ? atoi(argv[8]) : 1;
    char path[4096], uri[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 1; }
    LOAD(fmi2InstantiateTYPE *, fmi2Instantiate)
    LOAD(fmi2SetupExperimentTYPE *, fmi2SetupExperiment)
    LOAD(fmi2EnterInitializationModeTYPE *, fmi2EnterInitializationMode)
    LOAD(fmi2ExitInitializationModeTYPE *, fmi2ExitInitializationMode)
    LOAD(fmi2SetRealTYPE *, fmi2SetReal)
    LOAD(fmi2GetRealTYPE *, fmi2GetReal)
    LOAD(fmi2DoStepTYPE *, fmi2DoStep)
    LOAD(fmi2TerminateTYPE *, fmi2Terminate)
    LOAD(fmi2FreeInstanceTYPE *, fmi2FreeInstance)

    fmi2ValueReference in_vr[64], out_vr[64];
    fmi2Real in_v[64], out_v[64];
    size_t n_in = 0, n_out = 0;
    char *s = strdup(argv[6]);
    for (char *tok = strtok(s, ","); tok && n_in < 64; tok = strtok(NULL, ",")) {
        char *eq = strchr(tok, '=');
        if (!eq) continue;
        *eq = 0;
        in_vr[n_in] = (fmi2ValueReference)atoi(tok);
        in_v[n_in++] = atof(eq + 1);
    }
    s = strdup(argv[7]);
    for (char *tok = strtok(s, ","); tok && n_out < 64; tok = strtok(NULL, ","))
        out_vr[n_out++] = (fmi2ValueReference)atoi(tok);

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    for (int r = 0; r < runs; r++) {
        fmi2Component c = fmi2Instantiate("host", fmi2CoSimulation, guid, uri, &cb, fmi2False, fmi2False);
        if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); return 2; }
        CHECK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, n * H))
        CHECK(fmi2EnterInitializationMode(c))
        if (n_in) CHECK(fmi2SetReal(c, in_vr, n_in, in_v))
        CHECK(fmi2ExitInitializationMode(c))
        for (int k = 0; k <= n; k++) {
            if (k > 0) {
                if (n_in) CHECK(fmi2SetReal(c, in_vr, n_in, in_v))
                CHECK(fmi2DoStep(c, (k - 1) * H, H, fmi2True))
            }
            CHECK(fmi2GetReal(c, out_vr, n_out, out_v))
            printf("%.17g", k * H);
            for (size_t j = 0; j < n_out; j++) printf(" %.17g", out_v[j]);
            printf("\n");
        }
        fflush(stdout);
        CHECK(fmi2Terminate(c))
        fmi2FreeInstance(c);
    }
    if (dlclose(lib) != 0) { fprintf(stderr, "dlclose: %s\n", dlerror()); return 1; }
    fprintf(stderr, "freed\n");
    return 0;
}
