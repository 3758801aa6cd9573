/* The FMI 2.0 co-simulation functions of the compiled component FMUs (PIGovernor, FanLoad,
 * WindowClock), shared by all three and knowing nothing of any: a component is its variable
 * table (component_build.h, generated) and its physics (model.h's functions, one C file).
 *
 * In the manner of modelica/Reference-FMUs and mirroring the pythonfmu slave
 * (fmu_src/components/slave_template.py), whose messages it words the same way:
 *
 * - every entry point returns a status and first checks its instance and arguments (a null
 *   pointer, an unknown value reference, a variable of another type: fmi2Error, logged with
 *   the argument, nothing changed) and the instance's mode: instantiated -> initialization
 *   mode -> step mode -> terminated, each call allowed where FMI 2.0's state machine allows it;
 * - a refused value (NaN or infinite, out of range, not an integer, a fixed parameter after
 *   initialization) is fmi2Error with a message naming the variable, the value and the allowed
 *   range, and the instance is *refused*: exitInitializationMode and doStep refuse until
 *   fmi2Reset or a valid FMU state is restored (pythonfmu 0.7 can only log the refusal and
 *   return fmi2OK; a C FMU returns what happened);
 * - a step that does not start at the model's time, is not positive or passes stopTime is
 *   fmi2Error; a step the physics cannot take is fmi2Discard with its reason, the state kept;
 * - outputs are computed lazily (a flag cleared by setters and steps); in initialization mode
 *   they are those of a model initialized aside from the present parameters and inputs;
 * - an FMU state is one plain struct with a header (magic, version, component id = the
 *   build's uid, size) checked on deserialization, and every value checked again when it is
 *   set, so a corrupt or foreign state is fmi2Error and the instance keeps its own. States are
 *   owned by the instance that made them (a list), so a pointer that is not one of them is
 *   refused instead of read.
 *
 * Messages of status warning and above always reach the logger: they explain a status the
 * call returns. Memory comes from calloc/free (canNotUseMemoryManagementFunctions="true").
 *
 * This file holds the types every part shares (Instance, Snapshot, the modes) and #includes
 * the parts at its end, in this order, into one translation unit: glue_messages.h,
 * glue_arguments.h, glue_values.h, glue_snapshots.h (the glue's own functions, static), then
 * glue_life_cycle.h, glue_get_set.h, glue_stepping.h, glue_fmu_state.h (the fmi2 functions).
 * One unit, so the helpers stay static and the compiled library is the one a single file
 * gives, byte for byte; the parts are .h so that a build compiling every .c of sources/
 * (SourceFiles) compiles them once, through this file, and no part uses __FILE__ or
 * __LINE__.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

_Static_assert(sizeof(fmi2Integer) == 4, "fmi2Integer holds the tables' integers");

static const Variable VARIABLES[N_VARIABLES] = VARIABLE_TABLE;

#define INSTANCE_MAGIC 0x43475449u   /* "CGTI": a live instance of this library */
#define STATE_MAGIC 0x43475453u      /* "CGTS" */
#define STATE_VERSION 1u

typedef enum {
    INSTANTIATED = 1 << 0,
    INITIALIZATION_MODE = 1 << 1,
    STEP_MODE = 1 << 2,
    TERMINATED = 1 << 3,
} Mode;

#define ANY_MODE (INSTANTIATED | INITIALIZATION_MODE | STEP_MODE | TERMINATED)
#define GET_MODES (INITIALIZATION_MODE | STEP_MODE | TERMINATED)
#define SET_MODES (INSTANTIATED | INITIALIZATION_MODE | STEP_MODE)

static const char *const CATEGORIES[] = {"logStatusWarning", "logStatusDiscard",
                                         "logStatusError", "logStatusFatal", "logAll"};
#define N_CATEGORIES (sizeof CATEGORIES / sizeof CATEGORIES[0])
#define LOG_ALL 4

/* What an FMU state holds: as the Python slave's state, the mode (whether initialized), the
 * start time, every value and the physics' state; not stopTime, the refusal or the logging. */
typedef struct {
    uint32_t magic;
    uint32_t version;
    uint64_t component_id;
    uint64_t size;
    int32_t mode;
    Model model;
} Snapshot;

typedef struct StateNode {
    struct StateNode *next;
    Snapshot snapshot;
} StateNode;

typedef struct {
    uint32_t magic;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    bool logging_on;
    unsigned categories;         /* bit i: CATEGORIES[i] enabled */
    Mode mode;
    bool has_stop_time;
    double stop_time;
    bool outputs_valid;
    bool outputs_shown;          /* false: the outputs are 0 for want of a consistent state */
    bool refused;
    char refusal[MESSAGE_SIZE];  /* the first refused value */
    Model model;
    StateNode *states;
} Instance;

/* the parts, in the order of their definitions (see above) */
#include "glue_messages.h"
#include "glue_arguments.h"
#include "glue_values.h"
#include "glue_snapshots.h"
#include "glue_life_cycle.h"
#include "glue_get_set.h"
#include "glue_stepping.h"
#include "glue_fmu_state.h"
