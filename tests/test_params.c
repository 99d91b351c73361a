/* The params parser: every error gives "FILE:LINE: key:" exactly, valid files give the right
 * values, and the defaults are the paper's (numbers typed in from EQUATIONS.md's table). */
#include "check.h"
#include "params.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char *tmp_dir(void)
{
    const char *t = getenv("TMPDIR");
    return (t != NULL && t[0] != '\0') ? t : "/tmp";
}

/* Write `text` to a per-process temporary file; the path stays valid until the next call. */
static const char *write_tmp(const char *text)
{
    static char path[600];
    FILE *f;
    (void)snprintf(path, sizeof path, "%s/test_params_%ld.ini", tmp_dir(), (long)getpid());
    f = fopen(path, "w");
    CHECK(f != NULL);
    if (f != NULL) {
        fputs(text, f);
        CHECK(fclose(f) == 0);
    }
    return path;
}

/* Load `text`; it must fail with err starting "PATH:" + want (e.g. "3: mass_kg") + ":". */
static void expect_error(const char *text, const char *want, int line)
{
    char err[512], prefix[700];
    params_t p;
    const char *path = write_tmp(text);
    int rc = params_load(path, &p, err, sizeof err);
    (void)snprintf(prefix, sizeof prefix, "%s:%s:", path, want);
    if (rc != -1 || strncmp(err, prefix, strlen(prefix)) != 0) {
        check_fail(__FILE__, line, "rc %d, err \"%s\", want prefix \"%s\"", rc,
                   rc != 0 ? err : "", prefix);
    }
    (void)remove(path);
}
#define EXPECT_ERROR(text, want) expect_error(text, want, __LINE__)

static void expect_ok(const char *text, params_t *p, params_src_t *src, int line)
{
    char err[512] = "";
    const char *path = write_tmp(text);
    if (params_load_src(path, p, src, err, sizeof err) != 0) {
        check_fail(__FILE__, line, "want success, got \"%s\"", err);
    }
    (void)remove(path);
}
#define EXPECT_OK(text, p, src) expect_ok(text, p, src, __LINE__)

TEST(params_defaults_are_the_papers)
{
    params_t p;
    char err[256];
    params_defaults(&p);
    /* Table 2 */
    CHECK_NEAR(p.vehicle_mass_kg, 1450, 0);
    CHECK_NEAR(p.vehicle_frontal_area_m2, 2.711, 0);
    CHECK_NEAR(p.vehicle_wheel_radius_m, 0.43, 0);
    CHECK_NEAR(p.vehicle_drag_coefficient, 0.29, 0);
    CHECK_NEAR(p.vehicle_air_density_kg_m3, 1.204, 0);
    CHECK_NEAR(p.vehicle_rolling_resistance, 0.013, 0);
    CHECK_NEAR(p.vehicle_efficiency, 1.00, 0);
    CHECK_NEAR(p.vehicle_inertia_total_kgm2, 5.209, 0);
    CHECK_NEAR(p.vehicle_gear_ratio, 8.75, 0);
    CHECK_NEAR(p.vehicle_cg_to_front_axle_m, 1.4, 0);
    CHECK_NEAR(p.vehicle_cg_to_rear_axle_m, 1.4, 0);
    CHECK_NEAR(p.vehicle_cg_height_m, 0.5, 0);
    CHECK_NEAR(p.vehicle_road_angle_rad, 0, 0);
    CHECK_NEAR(p.vehicle_gravity_m_s2, 9.81, 0);
    CHECK_NEAR(p.vehicle_wheel_inertia_kgm2, 0, 0);
    CHECK_NEAR(p.vehicle_axle_inertia_kgm2, 0, 0);
    /* Table 4 */
    CHECK_NEAR(p.motor_ld_h, 0.17e-3, 0);
    CHECK_NEAR(p.motor_lq_h, 0.29e-3, 0);
    CHECK_NEAR(p.motor_flux_wb, 0.071, 0);
    CHECK_NEAR(p.motor_rs_ohm, 0.0083, 0);
    CHECK_NEAR(p.motor_poles, 8, 0);
    CHECK_NEAR(p.motor_rotor_inertia_kgm2, 0.089, 0);
    CHECK_NEAR(p.motor_viscous_friction_nms, 0.005, 0);
    /* Ts = 50 us */
    CHECK_NEAR(1.0 / p.sensing_pwm_hz, 50e-6, 1e-15);
    /* the defaults pass their own checks */
    CHECK(params_validate(&p, err, sizeof err) == 0);
}

TEST(params_valid_file_overrides_and_records_lines)
{
    params_t p;
    params_src_t src;
    EXPECT_OK("# a full-line comment\n"
              "\n"
              "  [ vehicle ]   # trailing comment on a section\n"
              "mass_kg=1500\n"
              "\t wheel_radius_m   =   0.3   # trailing comment\n"
              "road_angle_rad = -.05\r\n"
              "[motor]\n"
              "poles = +1e1\n"
              "[vehicle]\n"
              "gravity_m_s2 = 9.80665\n",
              &p, &src);
    CHECK_NEAR(p.vehicle_mass_kg, 1500, 0);
    CHECK_NEAR(p.vehicle_wheel_radius_m, 0.3, 0);
    CHECK_NEAR(p.vehicle_road_angle_rad, -0.05, 0);
    CHECK_NEAR(p.motor_poles, 10, 0);
    CHECK_NEAR(p.vehicle_gravity_m_s2, 9.80665, 0);
    CHECK_NEAR(p.motor_flux_wb, 0.071, 0);   /* untouched: default */
    CHECK_EQ_INT(src.line[PK_IDX_vehicle_mass_kg], 4);
    CHECK_EQ_INT(src.line[PK_IDX_vehicle_wheel_radius_m], 5);
    CHECK_EQ_INT(src.line[PK_IDX_vehicle_road_angle_rad], 6);
    CHECK_EQ_INT(src.line[PK_IDX_motor_poles], 8);
    CHECK_EQ_INT(src.line[PK_IDX_vehicle_gravity_m_s2], 10);
    CHECK_EQ_INT(src.line[PK_IDX_motor_flux_wb], 0);
}

TEST(params_empty_file_is_defaults)
{
    params_t p, d;
    params_src_t src;
    size_t i;
    EXPECT_OK("", &p, &src);
    params_defaults(&d);
    CHECK(memcmp(&p, &d, sizeof p) == 0);
    for (i = 0; i < param_key_count; i++) {
        CHECK_EQ_INT(src.line[i], 0);
    }
}

TEST(params_bounds_are_inclusive_where_closed)
{
    params_t p;
    EXPECT_OK("[vehicle]\nefficiency = 1\n[sensing]\npwm_hz = 1000\n", &p, NULL);
    CHECK_NEAR(p.vehicle_efficiency, 1.0, 0);
    EXPECT_OK("[sensing]\npwm_hz = 100000\n[motor]\npoles = 2\n", &p, NULL);
    CHECK_NEAR(p.sensing_pwm_hz, 100000, 0);
    CHECK_NEAR(p.motor_poles, 2, 0);
}

TEST(params_err_unknown_section)
{
    EXPECT_ERROR("[vehicle]\nmass_kg = 1400\n[gearbox]\n", "3: [gearbox]");
}

TEST(params_err_bad_section_line)
{
    EXPECT_ERROR("[vehicle\nmass_kg = 1400\n", "1: [vehicle");
    EXPECT_ERROR("[vehicle] mass_kg = 1400\n", "1: [vehicle] mass_kg = 1400");
}

TEST(params_err_unknown_key)
{
    EXPECT_ERROR("[vehicle]\nmass = 1400\n", "2: mass");
    /* a key of another section is unknown in this one */
    EXPECT_ERROR("[motor]\nmass_kg = 1400\n", "2: mass_kg");
}

TEST(params_err_duplicate_key)
{
    EXPECT_ERROR("[vehicle]\nmass_kg = 1400\n\nmass_kg = 1400\n", "4: mass_kg");
    /* also when the section is opened again */
    EXPECT_ERROR("[vehicle]\nmass_kg = 1400\n[motor]\n[vehicle]\nmass_kg = 1\n", "5: mass_kg");
}

TEST(params_err_missing_equals)
{
    EXPECT_ERROR("[vehicle]\nmass_kg 1400\n", "2: mass_kg 1400");
    EXPECT_ERROR("[vehicle]\n= 1400\n", "2: =");
}

TEST(params_err_key_outside_section)
{
    EXPECT_ERROR("# no section yet\nmass_kg = 1400\n", "2: mass_kg");
}

TEST(params_err_not_a_number)
{
    EXPECT_ERROR("[vehicle]\nmass_kg = heavy\n", "2: mass_kg");
    EXPECT_ERROR("[vehicle]\nmass_kg = 1.5kg\n", "2: mass_kg");
    EXPECT_ERROR("[vehicle]\nmass_kg = 1450 1\n", "2: mass_kg");
    EXPECT_ERROR("[vehicle]\nmass_kg = 0x5a0\n", "2: mass_kg");
    EXPECT_ERROR("[vehicle]\nmass_kg =\n", "2: mass_kg");
    EXPECT_ERROR("[vehicle]\nmass_kg = 1e\n", "2: mass_kg");
    EXPECT_ERROR("[vehicle]\nmass_kg = .\n", "2: mass_kg");
}

TEST(params_err_nan_inf)
{
    EXPECT_ERROR("[vehicle]\nmass_kg = nan\n", "2: mass_kg");
    EXPECT_ERROR("[vehicle]\nmass_kg = -inf\n", "2: mass_kg");
    EXPECT_ERROR("[vehicle]\nmass_kg = Infinity\n", "2: mass_kg");
    EXPECT_ERROR("[vehicle]\nmass_kg = 1e999\n", "2: mass_kg");
}

TEST(params_err_out_of_range)
{
    EXPECT_ERROR("[vehicle]\nmass_kg = 0\n", "2: mass_kg");          /* open minimum */
    EXPECT_ERROR("[vehicle]\nmass_kg = -1450\n", "2: mass_kg");
    EXPECT_ERROR("[vehicle]\nmass_kg = 1e6\n", "2: mass_kg");
    EXPECT_ERROR("[vehicle]\nroad_angle_rad = 0.6\n", "2: road_angle_rad");
}

TEST(params_err_efficiency)
{
    EXPECT_ERROR("[vehicle]\nefficiency = 0\n", "2: efficiency");
    EXPECT_ERROR("[vehicle]\nefficiency = 1.0001\n", "2: efficiency");
    EXPECT_ERROR("[vehicle]\nefficiency = -0.9\n", "2: efficiency");
}

TEST(params_err_pwm_hz)
{
    EXPECT_ERROR("[sensing]\npwm_hz = 999.9\n", "2: pwm_hz");
    EXPECT_ERROR("[sensing]\npwm_hz = 100001\n", "2: pwm_hz");
}

TEST(params_err_whole_numbers)
{
    EXPECT_ERROR("[sensing]\nadc_bits = 12.5\n", "2: adc_bits");
    EXPECT_ERROR("[sensing]\nangle_bits = 17\n", "2: angle_bits");
}

TEST(params_err_poles)
{
    EXPECT_ERROR("[motor]\npoles = 7\n", "2: poles");
    EXPECT_ERROR("[motor]\npoles = 1\n", "2: poles");
    EXPECT_ERROR("[motor]\npoles = 0\n", "2: poles");
    EXPECT_ERROR("[motor]\npoles = 8.5\n", "2: poles");
}

TEST(params_err_wheelbase)
{
    /* reported at the key of the rule set last */
    EXPECT_ERROR("[vehicle]\ncg_to_front_axle_m = 0\ncg_to_rear_axle_m = 0\n", "3: cg_to_rear_axle_m");
    EXPECT_ERROR("[vehicle]\ncg_to_rear_axle_m = 0\ncg_to_front_axle_m = 0\n", "3: cg_to_front_axle_m");
}

TEST(params_err_delta_m_undefined)
{
    /* m Rw^2 = 1450 * 0.43^2 = 268.1 kg m^2 */
    EXPECT_ERROR("[vehicle]\ninertia_total_kgm2 = 100\nwheel_inertia_kgm2 = 300\n", "3: wheel_inertia_kgm2");
    /* exactly equal: delta-m divides by zero; mass set last, so blamed */
    EXPECT_ERROR("[vehicle]\ninertia_total_kgm2 = 100\nwheel_inertia_kgm2 = 100\nwheel_radius_m = 1\n"
                 "mass_kg = 100\n", "5: mass_kg");
}

TEST(params_err_jstar_negative)
{
    /* Jw / G = 50 / 8.75 = 5.71 > Jtotal = 5.209 */
    EXPECT_ERROR("[vehicle]\nwheel_inertia_kgm2 = 50\n", "2: wheel_inertia_kgm2");
}

TEST(params_err_inductance_units)
{
    EXPECT_ERROR("[motor]\nld_h = 0.17\n", "2: ld_h");
    EXPECT_ERROR("[motor]\nlq_h = 0.29e-5\n", "2: lq_h");
}

TEST(params_err_angle_per_sample)
{
    /* 20000 rad/s / 1000 Hz = 20 rad per sample */
    EXPECT_ERROR("[sensing]\nmax_speed_radps = 20000\npwm_hz = 1000\n", "3: pwm_hz");
}

TEST(params_err_standstill_above_max)
{
    EXPECT_ERROR("[sensing]\nmax_speed_radps = 1.5\n", "2: max_speed_radps");
}

TEST(params_err_pll_unstable)
{
    /* wn Ts = 2 pi 1000 / 1000: far beyond the Jury bound */
    EXPECT_ERROR("[sensing]\npwm_hz = 1000\n[observer]\nspeed_bandwidth_hz = 1000\n", "4: speed_bandwidth_hz");
}

TEST(params_err_unreadable_file)
{
    char path[512], err[512], want[700];
    params_t p;
    (void)snprintf(path, sizeof path, "%s/no_such_dir_h2/x.ini", tmp_dir());
    (void)snprintf(want, sizeof want, "%s:0: ", path);
    CHECK(params_load(path, &p, err, sizeof err) == -1);
    CHECK(strncmp(err, want, strlen(want)) == 0);
    /* a directory opens but cannot be read */
    (void)snprintf(want, sizeof want, "%s:0: ", tmp_dir());
    CHECK(params_load(tmp_dir(), &p, err, sizeof err) == -1);
    CHECK(strncmp(err, want, strlen(want)) == 0);
}

TEST(params_err_line_too_long)
{
    char text[1200];
    memset(text, ' ', sizeof text);
    memcpy(text, "[vehicle]\n", 10);
    text[sizeof text - 2] = '\n';
    text[sizeof text - 1] = '\0';
    EXPECT_ERROR(text, "2");
}

TEST(params_validate_names_the_key)
{
    params_t p;
    char err[256];
    params_defaults(&p);
    p.vehicle_efficiency = 0.0;
    CHECK(params_validate(&p, err, sizeof err) == -1);
    CHECK(strncmp(err, "efficiency: ", 12) == 0);
    params_defaults(&p);
    p.vehicle_cg_to_front_axle_m = 0.0;
    p.vehicle_cg_to_rear_axle_m = 0.0;
    CHECK(params_validate(&p, err, sizeof err) == -1);
    CHECK(strncmp(err, "cg_to_rear_axle_m: ", 19) == 0);
}

TEST(params_locate_points_at_the_setting_line)
{
    params_t p;
    params_src_t src;
    char out[700], want[700];
    EXPECT_OK("[motor]\n\nflux_wb = 0.08\n", &p, &src);
    (void)snprintf(want, sizeof want, "%s:3: flux_wb: too big", src.file);
    params_locate(&src, "flux_wb: too big", out, sizeof out);
    CHECK(strcmp(out, want) == 0);
    params_locate(&src, "motor.flux_wb: too big", out, sizeof out);
    CHECK(strncmp(out, want, strlen(src.file) + 3) == 0);
    params_locate(&src, "motor_flux_wb: too big", out, sizeof out);
    CHECK(strncmp(out, want, strlen(src.file) + 3) == 0);
    /* a key that kept its default, and a word that is no key, are at line 0 */
    (void)snprintf(want, sizeof want, "%s:0: ld_h: x", src.file);
    params_locate(&src, "ld_h: x", out, sizeof out);
    CHECK(strcmp(out, want) == 0);
    (void)snprintf(want, sizeof want, "%s:0: calib: x", src.file);
    params_locate(&src, "calib: x", out, sizeof out);
    CHECK(strcmp(out, want) == 0);
}

TEST(params_markdown_table_has_every_key)
{
    FILE *f = tmpfile();
    char line[1024];
    size_t rows = 0, i;
    int saw_poles_even = 0;
    CHECK(f != NULL);
    if (f == NULL) {
        return;
    }
    params_print_markdown(f);
    rewind(f);
    while (fgets(line, sizeof line, f) != NULL) {
        rows++;
        if (strstr(line, "| poles |") != NULL && strstr(line, "even") != NULL) {
            saw_poles_even = 1;
        }
    }
    CHECK_EQ_INT(rows, param_key_count + 3);   /* the header, its rule and [motor] flux_map */
    CHECK(saw_poles_even);
    for (i = 0; i < param_key_count; i++) {
        char cellname[100];
        int found = 0;
        (void)snprintf(cellname, sizeof cellname, "| %s | %s |", param_keys[i].section,
                       param_keys[i].key);
        rewind(f);
        while (fgets(line, sizeof line, f) != NULL) {
            found |= strncmp(line, cellname, strlen(cellname)) == 0;
        }
        CHECK(found);
    }
    (void)fclose(f);
}
