/* A host with no Python (tests/fmu_src/native/test_native_host.py, test_native_win64.py): loads
 * CrossGearTrain's binary (dlopen; LoadLibrary on Windows) and drives it through FMI 2.0 alone.
 *
 *   host BINARY GUID CYCLES STEPS VR_F1 VR_TAU_IN VR_U1 [trace]
 *
 * 1. CYCLES times: instantiate, setupExperiment, enter/exitInitializationMode, one 1 ms doStep,
 *    terminate, freeInstance (every instance freed: valgrind counts what is left);
 * 2. two instances stepped STEPS x 1 ms at once in two threads, then the same two runs one
 *    after the other in this thread: the numbers must be the same bits (no state shared at
 *    process level).
 * Prints "cycles N F1 <F_mesh[1] after the last cycle's step>", "threads ok|DIFFER" and exits
 * 0 only if every call returned fmi2OK and the threads gave the sequential numbers. With
 * "trace", also "trace K F_mesh[1] u[1]" after each step K of the tau_in = 100 run (%.17g: the
 * same bits read back), for comparing two builds' trajectories. */
#ifdef _WIN32
#include <windows.h>
#else
#include <dlfcn.h>
#include <pthread.h>
#endif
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

static const char *FMU_GUID;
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

/* ---- the platform: the library and the threads ---- */

#ifdef _WIN32
typedef HMODULE Library;
typedef HANDLE Thread;
#define LOADER "LoadLibrary"

static Library open_library(const char *path) { return LoadLibraryA(path); }

static void *library_symbol(Library lib, const char *name) {
    /* a function pointer through void *, as dlsym gives it (POSIX allows, C leaves open) */
    FARPROC f = GetProcAddress(lib, name);
    void *p;
    memcpy(&p, &f, sizeof p);
    return p;
}

static const char *library_error(void) {
    static char text[32];
    snprintf(text, sizeof text, "error %lu", (unsigned long)GetLastError());
    return text;
}

static void close_library(Library lib) { FreeLibrary(lib); }
#else
typedef void *Library;
typedef pthread_t Thread;
#define LOADER "dlopen"

static Library open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *library_symbol(Library lib, const char *name) { return dlsym(lib, name); }
static const char *library_error(void) { return dlerror(); }
static void close_library(Library lib) { dlclose(lib); }
#endif

static void *symbol(Library lib, const char *name) {
    void *f = library_symbol(lib, name);
    if (!f) {
        fprintf(stderr, "no symbol %s: %s\n", name, library_error());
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
    fmi2Component c = F.instantiate(name, fmi2CoSimulation, FMU_GUID, "", &CALLBACKS,
                                    fmi2False, fmi2False);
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

#ifdef _WIN32
static DWORD WINAPI run_thread(LPVOID arg) {
    run(arg);
    return 0;
}

static int start_thread(Thread *t, Run *r) {
    *t = CreateThread(NULL, 0, run_thread, r, 0, NULL);
    return *t ? 0 : 1;
}

static void join_thread(Thread t) {
    WaitForSingleObject(t, INFINITE);
    CloseHandle(t);
}
#else
static int start_thread(Thread *t, Run *r) { return pthread_create(t, NULL, run, r); }
static void join_thread(Thread t) { pthread_join(t, NULL); }
#endif

int main(int argc, char **argv) {
    int trace = argc == 9 && strcmp(argv[8], "trace") == 0;
    if (argc != 8 && !trace) {
        fprintf(stderr, "usage: host BINARY GUID CYCLES STEPS VR_F1 VR_TAU_IN VR_U1 [trace]\n");
        return 2;
    }
    Library lib = open_library(argv[1]);
    if (!lib) {
        fprintf(stderr, LOADER ": %s\n", library_error());
        return 2;
    }
    FMU_GUID = argv[2];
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
    Thread threads[2];
    for (int i = 0; i < 2; i++) {
        threaded[i].tau_in = sequential[i].tau_in = i == 0 ? 100.0 : 150.0;
        threaded[i].steps = sequential[i].steps = steps;
        if (start_thread(&threads[i], &threaded[i]) != 0) return 4;
    }
    for (int i = 0; i < 2; i++) join_thread(threads[i]);
    for (int i = 0; i < 2; i++) run(&sequential[i]);
    int same = 1;
    for (int i = 0; i < 2; i++)
        same = same && memcmp(threaded[i].trace, sequential[i].trace,
                              sizeof threaded[i].trace) == 0;
    printf("threads %s F1 %.17g %.17g\n", same ? "ok" : "DIFFER", threaded[0].trace[0][steps - 1],
           threaded[1].trace[0][steps - 1]);
    for (int k = 0; trace && k < steps; k++)
        printf("trace %d %.17g %.17g\n", k + 1, threaded[0].trace[0][k], threaded[0].trace[1][k]);
    close_library(lib);
    return same ? 0 : 5;
}
