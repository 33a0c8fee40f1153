/* Preloaded into lcm-logger (LD_PRELOAD) by tools/hexapod run: gives the
 * logger's subscription a deep receive queue.
 *
 * Why: lcm-logger 1.3.1 subscribes with LCM's default queue of 30 messages and
 * has no flag to change it. LCM's receive thread drops every message that
 * arrives while 30 are waiting for the logger's main thread, so a logger kept
 * off the CPU for ~10 control periods of a lock-step run (3 messages a period)
 * loses messages. Measured here as an unprivileged user, with the logger
 * stopped for 30 ms of every 150 ms (SIGSTOP/SIGCONT): 2 of 2 20 s lock-step
 * runs lost 3-14 states at a time while the kernel's UDP counters showed no
 * drop, so the loss was in that queue; with this library, 0 of 2 lost any.
 * tests/system/test_logger_queue.py repeats it (pauses of ~200 messages), with
 * LCM's queue as the control that must lose. Real-time priority for the logger (root) only makes the
 * starvation rarer; this removes the limit for every user.
 *
 * The capacity comes from HEXAPOD_LOGGER_QUEUE (messages); without it this
 * library changes nothing. Memory is bounded by the capacity times the
 * message size (HEXAPOD_STATE, the largest, is under 1 kB).
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>

#include <lcm/lcm.h>

typedef lcm_subscription_t *(*subscribe_fn)(lcm_t *, const char *, lcm_msg_handler_t, void *);

lcm_subscription_t *lcm_subscribe(lcm_t *lcm, const char *channel, lcm_msg_handler_t handler, void *userdata)
{
    subscribe_fn real_subscribe = (subscribe_fn)dlsym(RTLD_NEXT, "lcm_subscribe");
    if (!real_subscribe) {
        fprintf(stderr, "lcm_logger_queue: lcm_subscribe not found after this library\n");
        return NULL;
    }
    lcm_subscription_t *subscription = real_subscribe(lcm, channel, handler, userdata);
    const char *capacity = getenv("HEXAPOD_LOGGER_QUEUE");
    if (subscription && capacity) {
        char *end = NULL;
        long messages = strtol(capacity, &end, 10);
        if (end == capacity || *end != '\0' || messages < 1 || messages > 100000000) {
            fprintf(stderr, "lcm_logger_queue: HEXAPOD_LOGGER_QUEUE=%s is not a message count; queue left at LCM's default\n",
                    capacity);
        } else if (lcm_subscription_set_queue_capacity(subscription, (int)messages) != 0) {
            fprintf(stderr, "lcm_logger_queue: lcm_subscription_set_queue_capacity(%ld) failed\n", messages);
        }
    }
    return subscription;
}
