/* Example match-computer loop: load tables from a file, read vision frames from a
 * text file, print the wheel commands the engine gives for each.
 *
 * Usage: play_frames TABLES.bin FRAMES.txt
 * FRAMES.txt: one frame per line, '#' starts a comment; whitespace-separated
 *   frame_counter game_state ball_seen ball_x ball_y
 *   then 5 x (seen x y theta) for our robots, then 5 x for theirs
 * (mm and rad, decimals allowed). Values are quantised like the Python wrapper:
 * coordinates clamped to +-6000 mm, angles reduced to [-pi, pi), then rounded
 * half away from zero to Q16; a non-finite value makes its object unseen.
 * Output, one line per frame: counter, then vL vR for robots 0..4, then " |"
 * and the five action numbers.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "mirosot.h"

#define MAX_TABLE_BYTES (8u * 1024u * 1024u)
#define FIELDS (5 + 2 * 5 * 4)

static uint8_t table_bytes[MAX_TABLE_BYTES]; /* the caller owns the table bytes */
static engine_t engine;                      /* ... and the engine state */

static q16_t quantize(double v)
{
    double m = floor(fabs(v) * 65536.0 + 0.5);
    if (m > 2147483647.0) m = 2147483647.0;
    return (q16_t)(v < 0 ? -m : m);
}

static q16_t coord(double v)
{
    if (v > 6000.0) v = 6000.0;
    if (v < -6000.0) v = -6000.0;
    return quantize(v);
}

static q16_t angle(double a)
{
    const double two_pi = 6.283185307179586;
    double r = fmod(a + 3.141592653589793, two_pi);
    if (r < 0) r += two_pi;
    return quantize(r - 3.141592653589793);
}

static int finite4(const double *v, int n)
{
    int i;
    for (i = 0; i < n; i++)
        if (!isfinite(v[i])) return 0;
    return 1;
}

static void set_robot(mirosot_robot_t *r, const double *v)
{
    r->seen = (finite4(v, 4) && v[0] != 0.0) ? 1 : 0;
    r->x = r->seen ? coord(v[1]) : 0;
    r->y = r->seen ? coord(v[2]) : 0;
    r->theta = r->seen ? angle(v[3]) : 0;
}

static int parse_line(char *line, double *v)
{
    int n = 0;
    char *tok = strtok(line, " \t\r\n");
    while (tok != NULL && n < FIELDS) {
        char *end;
        v[n++] = strtod(tok, &end);
        if (*end != '\0') return -1;
        tok = strtok(NULL, " \t\r\n");
    }
    return (n == FIELDS && tok == NULL) ? 0 : -1;
}

int main(int argc, char **argv)
{
    mirosot_tables_t tables;
    mirosot_frame_t frame;
    mirosot_commands_t cmd;
    char line[4096];
    size_t len;
    long lineno = 0;
    int rc, i;
    FILE *fp;
    if (argc != 3) {
        fprintf(stderr, "usage: %s TABLES.bin FRAMES.txt\n", argv[0]);
        return 2;
    }
    fp = fopen(argv[1], "rb");
    if (fp == NULL) {
        perror(argv[1]);
        return 1;
    }
    len = fread(table_bytes, 1, MAX_TABLE_BYTES, fp);
    fclose(fp);
    rc = mirosot_tables_load(&tables, table_bytes, len);
    if (rc != MIROSOT_TABLES_OK) {
        fprintf(stderr, "%s: tables refused (error %d)\n", argv[1], rc);
        return 1;
    }
    if (mirosot_engine_init(&engine, &tables) != MIROSOT_ENGINE_OK) return 1;
    fp = fopen(argv[2], "r");
    if (fp == NULL) {
        perror(argv[2]);
        return 1;
    }
    while (fgets(line, sizeof line, fp) != NULL) {
        double v[FIELDS];
        char *hash = strchr(line, '#');
        lineno++;
        if (hash != NULL) *hash = '\0';
        if (strspn(line, " \t\r\n") == strlen(line)) continue;
        if (parse_line(line, v) != 0) {
            fprintf(stderr, "%s:%ld: expected %d numbers\n", argv[2], lineno, FIELDS);
            fclose(fp);
            return 1;
        }
        frame.frame = (uint32_t)(unsigned long)v[0];
        frame.game_state = (int32_t)v[1];
        frame.ball_seen = (finite4(&v[2], 3) && v[2] != 0.0) ? 1 : 0;
        frame.ball_x = frame.ball_seen ? coord(v[3]) : 0;
        frame.ball_y = frame.ball_seen ? coord(v[4]) : 0;
        for (i = 0; i < 5; i++) {
            set_robot(&frame.ours[i], &v[5 + 4 * i]);
            set_robot(&frame.theirs[i], &v[25 + 4 * i]);
        }
        mirosot_engine_step(&engine, &frame, &cmd);
        printf("%lu", (unsigned long)frame.frame);
        for (i = 0; i < 5; i++) printf(" %d %d", (int)cmd.wheel[i][0], (int)cmd.wheel[i][1]);
        printf(" |");
        for (i = 0; i < 5; i++) printf(" %d", (int)engine.actions[i]);
        printf("\n");
    }
    fclose(fp);
    return 0;
}
