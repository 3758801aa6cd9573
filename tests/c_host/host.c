/* A host with no Python (tests/test_native_host.py): loads CrossGearTrain's binary with dlopen
 * and drives it through FMI 2.0 alone.
 *
 *   host BINARY GUID CYCLES STEPS
 *
 * 1. CYCLES times: instantiate, setupExperiment, enter/exitInitializationMode, one 1 ms doStep,
 *    terminate, freeInstance (every instance freed: valgrind counts what is left);
 * 2. two instances stepped STEPS x 1 ms at once in two threads, then the same two runs one
 *    after the other in this thread: the numbers must be the same bits (no state shared at
 *    process level).
 * Prints "cycles N F1 <F_mesh[1] after the last cycle's step>", "threads ok|DIFFER" and exits
 * 0 only if every call returned fmi2OK and the threads gave the sequential numbers. */
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *step;
    fmi2TerminateTYPE *terminate;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
} F;

static const char *GUID;
static unsigned VR_F1, VR_TAU_IN, VR_U1;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category);
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
}

static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};

static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "no symbol %s: %s\n", name, dlerror());
        exit(2);
    }
    return f;
}

#define CHECK(call)                                                              \
    do {                                                                         \
        fmi2Status st_ = (call);                                                 \
        if (st_ != fmi2OK) {                                                     \
            fprintf(stderr, "%s returned %d (line %d)\n", #call, (int)st_, __LINE__); \
            exit(3);                                                             \
        }                                                                        \
    } while (0)

static fmi2Component ready(const char *name, double tau_in) {
    fmi2Component c = F.instantiate(name, fmi2CoSimulation, GUID, "", &CALLBACKS, fmi2False,
                                    fmi2False);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate failed\n");
        exit(3);
    }
    CHECK(F.set_real(c, &VR_TAU_IN, 1, &tau_in));
    CHECK(F.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    CHECK(F.enter(c));
    CHECK(F.exit_init(c));
    return c;
}

typedef struct {
    double tau_in;
    int steps;
    double trace[2][4096];
} Run;

static void *run(void *arg) {
    Run *r = arg;
    char name[32];
    snprintf(name, sizeof name, "run%g", r->tau_in);
    fmi2Component c = ready(name, r->tau_in);
    for (int k = 0; k < r->steps; k++) {
        CHECK(F.step(c, k * 1e-3, 1e-3, fmi2True));
        CHECK(F.get_real(c, &VR_F1, 1, &r->trace[0][k]));
        CHECK(F.get_real(c, &VR_U1, 1, &r->trace[1][k]));
    }
    CHECK(F.terminate(c));
    F.free_instance(c);
    return NULL;
}

int main(int argc, char **argv) {
    if (argc != 8) {
        fprintf(stderr, "usage: host BINARY GUID CYCLES STEPS VR_F1 VR_TAU_IN VR_U1\n");
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "dlopen: %s\n", dlerror());
        return 2;
    }
    GUID = argv[2];
    int cycles = atoi(argv[3]), steps = atoi(argv[4]);
    VR_F1 = (unsigned)atoi(argv[5]);
    VR_TAU_IN = (unsigned)atoi(argv[6]);
    VR_U1 = (unsigned)atoi(argv[7]);
    if (steps > 4096) steps = 4096;
    F.instantiate = symbol(lib, "fmi2Instantiate");
    F.free_instance = symbol(lib, "fmi2FreeInstance");
    F.setup = symbol(lib, "fmi2SetupExperiment");
    F.enter = symbol(lib, "fmi2EnterInitializationMode");
    F.exit_init = symbol(lib, "fmi2ExitInitializationMode");
    F.step = symbol(lib, "fmi2DoStep");
    F.terminate = symbol(lib, "fmi2Terminate");
    F.get_real = symbol(lib, "fmi2GetReal");
    F.set_real = symbol(lib, "fmi2SetReal");

    double f1 = 0.0;
    for (int n = 0; n < cycles; n++) {
        fmi2Component c = ready("cycle", 100.0);
        CHECK(F.step(c, 0.0, 1e-3, fmi2True));
        CHECK(F.get_real(c, &VR_F1, 1, &f1));
        CHECK(F.terminate(c));
        F.free_instance(c);
    }
    printf("cycles %d F1 %.17g\n", cycles, f1);

    static Run threaded[2], sequential[2];
    pthread_t threads[2];
    for (int i = 0; i < 2; i++) {
        threaded[i].tau_in = sequential[i].tau_in = i == 0 ? 100.0 : 150.0;
        threaded[i].steps = sequential[i].steps = steps;
        if (pthread_create(&threads[i], NULL, run, &threaded[i]) != 0) return 4;
    }
    for (int i = 0; i < 2; i++) pthread_join(threads[i], NULL);
    for (int i = 0; i < 2; i++) run(&sequential[i]);
    int same = 1;
    for (int i = 0; i < 2; i++)
        same = same && memcmp(threaded[i].trace, sequential[i].trace,
                              sizeof threaded[i].trace) == 0;
    printf("threads %s F1 %.17g %.17g\n", same ? "ok" : "DIFFER", threaded[0].trace[0][steps - 1],
           threaded[1].trace[0][steps - 1]);
    dlclose(lib);
    return same ? 0 : 5;
}
