/* The bare-metal test program (QEMU mps2-an385 / mps2-an386, semihosting):
 * runs the loader, both teams' engines and the radio decoder on the golden
 * vectors compiled in, compares each result section's CRC-32 with the x86
 * one (vectors.h), writes every result word to cortex_m_out.bin and the
 * per-step costs to cortex_m_cost.bin (in QEMU's working directory) for
 * tests/cortex_m/compare.py, and exits 0 only when every section matched. */
#include "harness.h"
#include "mirosot.h"
#include "print.h"
#include "probe.h"
#include "radio_decoder.h"
#include "vectors.h"

#if defined(__ARM_ARCH_7EM__)
#define CORE "cortex-m4"
#else
#define CORE "cortex-m3"
#endif

#define N_TEAMS 4 /* vectors.S holds team0..team3 */
typedef char vec_team_count_check[VEC_N_TEAMS == N_TEAMS ? 1 : -1];

static sink_t results, costs;

const uint8_t *harness_team(uint32_t team, uint32_t *len)
{
    if (team == 0u) {
        *len = (uint32_t)(vec_team0_end - vec_team0);
        return vec_team0;
    }
    if (team == 1u) {
        *len = (uint32_t)(vec_team1_end - vec_team1);
        return vec_team1;
    }
    if (team == 2u) {
        *len = (uint32_t)(vec_team2_end - vec_team2);
        return vec_team2;
    }
    if (team == 3u) {
        *len = (uint32_t)(vec_team3_end - vec_team3);
        return vec_team3;
    }
    *len = 0u;
    return 0;
}

static int32_t check(const char *prefix, const char *name, const sink_t *s, uint32_t crc,
                     uint32_t words)
{
    int32_t ok = s->crc == crc && s->words == words;
    print_str(ok ? "OK   " : "FAIL ");
    print_str(prefix);
    print_str(name);
    print_str(": ");
    print_u32(s->words);
    print_str(" words, crc32 ");
    print_hex(s->crc);
    print_str(", x86 ");
    print_hex(crc);
    print_str("\n");
    return ok ? 0 : 1;
}

static void report_cost(const char *name, const cost_t *c)
{
    print_str("cost ");
    print_str(name);
    print_str(": calls ");
    print_u32(c->calls);
    print_str(", max stack ");
    print_u32(c->max_stack);
    print_str(" B, max ticks ");
    print_u32(c->max_ticks);
    print_str(", total ticks ");
    print_u32((uint32_t)c->total_ticks);
    print_str("\n");
}

static void cost_words(sink_t *s, const cost_t *c)
{
    sink_word(s, (int32_t)c->calls);
    sink_word(s, (int32_t)c->max_stack);
    sink_word(s, (int32_t)c->max_ticks);
    sink_word(s, (int32_t)(uint32_t)c->total_ticks);
}

int main(void)
{
    static const char *const team_names[N_TEAMS] = VEC_TEAM_NAMES;
    static const uint32_t team_crc[N_TEAMS] = VEC_TEAM_CRCS;
    static const uint32_t team_words[N_TEAMS] = VEC_TEAM_WORDS;
    static cost_t step[N_TEAMS];
    cost_t load = {0u, 0u, 0u, 0u}, radio = {0u, 0u, 0u, 0u}; /* calls, stack, max, total */
    int32_t failed = 0, rc;
    uint32_t team, t0;
    print_str("cortex_m harness on " CORE ": engine_t ");
    print_u32((uint32_t)sizeof(engine_t));
    print_str(" B, mirosot_tables_t ");
    print_u32((uint32_t)sizeof(mirosot_tables_t));
    print_str(" B, radio_robot_t ");
    print_u32((uint32_t)sizeof(radio_robot_t));
    print_str(" B\n");
    if (sink_open(&results, "cortex_m_out.bin") != 0 || sink_open(&costs, "cortex_m_cost.bin") != 0) {
        print_str("FAIL cannot open the output files through semihosting\n");
        return 2;
    }
    probe_ticks_start();
    /* calibration: a loop of a known instruction count (4 per pass: subs, nop, nop, bne) */
    t0 = probe_ticks_now();
    __asm__ volatile("movw r0, #25000\n1:\n\tsubs r0, r0, #1\n\tnop\n\tnop\n\tbne 1b" ::: "r0", "cc");
    sink_word(&costs, (int32_t)probe_ticks_since(t0));
    run_tables(&results, &load);
    failed |= check("", "tables", &results, VEC_CRC_TABLES, VEC_WORDS_TABLES);
    for (team = 0; team < N_TEAMS; team++) {
        rc = run_engine(&results, team, &step[team], &costs);
        if (rc != 0) {
            print_str("FAIL engine_");
            print_str(team_names[team]);
            print_str(": tables refused, code ");
            print_i32(rc);
            print_str("\n");
            failed = 1;
            continue;
        }
        failed |= check("engine_", team_names[team], &results, team_crc[team], team_words[team]);
    }
    run_radio(&results, &radio);
    failed |= check("", "radio", &results, VEC_CRC_RADIO, VEC_WORDS_RADIO);
    cost_words(&costs, &load);
    for (team = 0; team < N_TEAMS; team++) cost_words(&costs, &step[team]);
    cost_words(&costs, &radio);
    sink_word(&costs, (int32_t)sizeof(engine_t));
    sink_word(&costs, (int32_t)sizeof(mirosot_tables_t));
    sink_word(&costs, (int32_t)sizeof(radio_robot_t));
    report_cost("tables_load", &load);
    for (team = 0; team < N_TEAMS; team++) report_cost(team_names[team], &step[team]);
    report_cost("radio_rx_byte", &radio);
    if (sink_close(&results) != 0 || sink_close(&costs) != 0) {
        print_str("FAIL writing the output files\n");
        failed = 1;
    }
    print_str(failed ? "cortex_m harness: FAILED\n" : "cortex_m harness: all sections bit-identical to x86\n");
    return failed ? 1 : 0;
}
