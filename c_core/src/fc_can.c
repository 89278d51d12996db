/* fc_can.c - pack and check the protocol's frames (layouts: fc_can.h). */
#include "pyfc/fc_can.h"
#include "fc_math.h"

#ifdef FC_REAL_FLOAT
#define FC_ROUND roundf
#else
#define FC_ROUND round
#endif

#define CRC16_BYTES 2
#define FLOAT32_NA 0xFFFFFFFFu /* J1939's all-ones "not available"; a NaN */

/* Bytes of one fixed-point value; 0 for float32. */
static int value_bytes(int encoding)
{
    return encoding == FC_CAN_INT16 ? 2 : encoding == FC_CAN_INT24 ? 3 : 0;
}

/* The largest raw magnitude; the code one below its negative is reserved. */
static int32_t raw_max(int encoding)
{
    return encoding == FC_CAN_INT16 ? INT32_C(32767) : INT32_C(8388607);
}

/* The smallest valid CAN FD length >= need (need <= 64). */
static int fd_length(int need)
{
    static const int lengths[] = {8, 12, 16, 20, 24, 32, 48, 64};
    for (int i = 0; i < (int)(sizeof lengths / sizeof lengths[0]); i++)
        if (lengths[i] >= need)
            return lengths[i];
    return 0;
}

static fc_status group_init(fc_can_group *g, const fc_can_layout *l)
{
    if (!l)
        return FC_E_NULL;
    int max_values;
    switch (l->encoding) {
    case FC_CAN_INT16:
        max_values = FC_CAN_MAX_VALUES;
        break;
    case FC_CAN_INT24:
        max_values = 4;
        break;
    case FC_CAN_FLOAT32:
        max_values = FC_CAN_MAX_VALUES;
        break;
    default:
        return FC_E_CAN_ENCODING;
    }
    if (l->n_values < 1 || l->n_values > max_values)
        return FC_E_CAN_VALUES;
    fc_can_group out;
    out.layout = *l;
    if (l->encoding == FC_CAN_FLOAT32) {
        for (int k = 0; k < FC_CAN_MAX_VALUES; k++)
            out.layout.lsb[k] = FC_R(0);
        out.per_frame = l->n_values;
        out.dlc = fd_length(4 * l->n_values + 1 + CRC16_BYTES);
        out.fd = 1;
        if (FC_CAN_MAX_DATA <= FC_CAN_CLASSIC_DLC || out.dlc > FC_CAN_MAX_DATA) /* 8: a classic-only build */
            return FC_E_CAN_FD;
    } else {
        for (int k = 0; k < l->n_values; k++)
            if (!FC_IS_FINITE(l->lsb[k]) || !(l->lsb[k] > FC_R(0)) ||
                l->lsb[k] > FC_REAL_MAX / (fc_real)raw_max(l->encoding)) /* every code decodes finite */
                return FC_E_CAN_LSB;
        for (int k = l->n_values; k < FC_CAN_MAX_VALUES; k++)
            out.layout.lsb[k] = FC_R(0);
        out.per_frame = (FC_CAN_CLASSIC_DLC - 2) / value_bytes(l->encoding);
        out.dlc = FC_CAN_CLASSIC_DLC;
        out.fd = 0;
    }
    out.parts = (l->n_values + out.per_frame - 1) / out.per_frame;
    *g = out;
    return FC_OK;
}

fc_status fc_can_codec_init(fc_can_codec *c, const fc_can_layout *state, const fc_can_layout *reference)
{
    if (!c)
        return FC_E_NULL;
    fc_can_codec out;
    fc_status st = group_init(&out.state, state);
    if (st != FC_OK)
        return st;
    if ((st = group_init(&out.reference, reference)) != FC_OK)
        return st;
    *c = out;
    return FC_OK;
}

/* The CRCs four bits at a time (MSB first): 16-entry tables, 48 bytes of constants. */
static const uint8_t crc8_nibble[16] = {0x00u, 0x1Du, 0x3Au, 0x27u, 0x74u, 0x69u, 0x4Eu, 0x53u,
                                        0xE8u, 0xF5u, 0xD2u, 0xCFu, 0x9Cu, 0x81u, 0xA6u, 0xBBu}; /* poly 0x1D */
static const uint16_t crc16_nibble[16] = {0x0000u, 0x1021u, 0x2042u, 0x3063u, 0x4084u, 0x50A5u, 0x60C6u, 0x70E7u,
                                          0x8108u, 0x9129u, 0xA14Au, 0xB16Bu, 0xC18Cu, 0xD1ADu, 0xE1CEu,
                                          0xF1EFu}; /* poly 0x1021 */

static uint8_t crc8_byte(uint8_t crc, uint8_t b)
{
    crc = (uint8_t)(crc ^ b);
    crc = (uint8_t)((unsigned)(crc << 4) ^ crc8_nibble[crc >> 4]);
    return (uint8_t)((unsigned)(crc << 4) ^ crc8_nibble[crc >> 4]);
}

static uint16_t crc16_byte(uint16_t crc, uint8_t b)
{
    crc = (uint16_t)(crc ^ ((unsigned)b << 8));
    crc = (uint16_t)((unsigned)(crc << 4) ^ crc16_nibble[crc >> 12]);
    return (uint16_t)((unsigned)(crc << 4) ^ crc16_nibble[crc >> 12]);
}

uint8_t fc_can_crc8(uint32_t id, const uint8_t *data, int len)
{
    uint8_t crc = crc8_byte(crc8_byte(0xFFu, (uint8_t)(id & 0xFFu)), (uint8_t)((id >> 8) & 0x07u));
    for (int i = 0; data && i < len; i++) /* NULL data: the ID alone */
        crc = crc8_byte(crc, data[i]);
    return (uint8_t)(crc ^ 0xFFu);
}

uint16_t fc_can_crc16(uint32_t id, const uint8_t *data, int len)
{
    uint16_t crc = crc16_byte(crc16_byte(0xFFFFu, (uint8_t)(id & 0xFFu)), (uint8_t)((id >> 8) & 0x07u));
    for (int i = 0; data && i < len; i++)
        crc = crc16_byte(crc, data[i]);
    return crc;
}

fc_status fc_can_pack_sync(uint8_t counter, fc_can_frame *out)
{
    if (!out)
        return FC_E_NULL;
    out->id = FC_CAN_ID_SYNC;
    out->dlc = 1;
    out->fd = 0;
    for (int i = 0; i < FC_CAN_MAX_DATA; i++)
        out->data[i] = 0;
    out->data[0] = counter;
    return FC_OK;
}

/* float32 bits of a finite value, or the "not available" code when it does not fit */
static uint32_t float32_bits(fc_real v, int *fits)
{
#ifdef FC_REAL_FLOAT
    *fits = 1; /* a finite float is a float32 */
#else
    *fits = fabs(v) <= (double)FLT_MAX; /* checked first: the conversion of a larger double is undefined */
    if (!*fits)
        return FLOAT32_NA;
#endif
    union {
        float f;
        uint32_t u;
    } pun;
    pun.f = (float)v;
    return pun.u;
}

static void put_le(uint8_t *p, uint32_t u, int bytes)
{
    for (int b = 0; b < bytes; b++)
        p[b] = (uint8_t)((u >> (8 * b)) & 0xFFu);
}

static uint32_t get_le(const uint8_t *p, int bytes)
{
    uint32_t u = 0;
    for (int b = 0; b < bytes; b++)
        u |= (uint32_t)p[b] << (8 * b);
    return u;
}

/* Offset of the counter: right after the frame's value slots. */
static int counter_offset(const fc_can_group *g)
{
    return g->fd ? 4 * g->per_frame : g->per_frame * value_bytes(g->layout.encoding);
}

static void seal(const fc_can_group *g, fc_can_frame *f)
{
    if (g->fd) {
        const uint16_t crc = fc_can_crc16(f->id, f->data, g->dlc - CRC16_BYTES);
        put_le(f->data + g->dlc - CRC16_BYTES, crc, CRC16_BYTES);
    } else {
        f->data[g->dlc - 1] = fc_can_crc8(f->id, f->data, g->dlc - 1);
    }
}

static fc_status pack_group(const fc_can_group *g, uint32_t id, int part, const fc_real *values, uint8_t counter,
                            fc_can_frame *out, unsigned *out_of_range)
{
    if (!values || !out)
        return FC_E_NULL;
    if (g->parts < 1) /* a codec that fc_can_codec_init never accepted */
        return FC_E_NOT_INITIALISED;
    if (part < 0 || part >= g->parts)
        return FC_E_CAN_PART;
    const int first = part * g->per_frame;
    const int n = g->layout.n_values - first < g->per_frame ? g->layout.n_values - first : g->per_frame;
    for (int k = 0; k < n; k++)
        if (!FC_IS_FINITE(values[first + k]))
            return FC_E_NONFINITE_INPUT;
    fc_can_frame f;
    f.id = id;
    f.dlc = (uint8_t)g->dlc;
    f.fd = (uint8_t)g->fd;
    for (int i = 0; i < FC_CAN_MAX_DATA; i++)
        f.data[i] = 0;
    unsigned marked = 0;
    const int bytes = value_bytes(g->layout.encoding);
    for (int k = 0; k < n; k++) {
        const fc_real v = values[first + k];
        int fits;
        if (g->fd) {
            put_le(f.data + 4 * k, float32_bits(v, &fits), 4);
        } else {
            const int32_t top = raw_max(g->layout.encoding);
            const fc_real r = FC_ROUND(v / g->layout.lsb[first + k]);
            fits = r >= -(fc_real)top && r <= (fc_real)top; /* false for an overflow to inf too */
            const int32_t raw = fits ? (int32_t)r : -top - 1;
            put_le(f.data + bytes * k, (uint32_t)raw, bytes); /* two's complement, the low bytes */
        }
        if (!fits)
            marked |= 1u << k;
    }
    f.data[counter_offset(g)] = counter;
    seal(g, &f);
    *out = f;
    if (out_of_range)
        *out_of_range = marked;
    return FC_OK;
}

fc_status fc_can_pack_reference(const fc_can_codec *c, int part, const fc_real *yr, uint8_t counter,
                                fc_can_frame *out, unsigned *out_of_range)
{
    if (!c)
        return FC_E_NULL;
    return pack_group(&c->reference, (uint32_t)(FC_CAN_ID_REFERENCE + part), part, yr, counter, out,
                      out_of_range);
}

fc_status fc_can_pack_state(const fc_can_codec *c, int agent, int part, const fc_real *x, uint8_t counter,
                            fc_can_frame *out, unsigned *out_of_range)
{
    if (!c)
        return FC_E_NULL;
    if (agent < 1 || agent > FC_CAN_MAX_AGENT)
        return FC_E_CAN_AGENT;
    const uint32_t id = (uint32_t)(FC_CAN_ID_STATE + FC_CAN_STATE_PART_STRIDE * part + agent);
    return pack_group(&c->state, id, part, x, counter, out, out_of_range);
}

/* value of a fixed-point code; the reserved code is "not available" */
static fc_real fixed_value(uint32_t u, int bytes, fc_real lsb, int *valid)
{
    const uint32_t sign = (uint32_t)1 << (8 * bytes - 1);
    const int32_t raw = (u & sign) ? -(int32_t)(2 * sign - u) : (int32_t)u; /* two's complement, no impl.-defined cast */
    *valid = raw != -(int32_t)sign;
    return *valid ? (fc_real)raw * lsb : FC_R(0);
}

static fc_real float32_value(uint32_t u, int *valid)
{
    union {
        uint32_t u;
        float f;
    } pun;
    pun.u = u;
    *valid = isfinite(pun.f);
    return *valid ? (fc_real)pun.f : FC_R(0);
}

fc_status fc_can_unpack(const fc_can_codec *c, const fc_can_frame *f, fc_can_message *msg)
{
    if (!c || !f || !msg)
        return FC_E_NULL;
    if (c->state.parts < 1 || c->reference.parts < 1)
        return FC_E_NOT_INITIALISED;
    fc_can_message m;
    const fc_can_group *g;
    m.agent = m.part = m.first = m.count = 0;
    m.invalid = 0;
    for (int k = 0; k < FC_CAN_MAX_VALUES; k++)
        m.value[k] = FC_R(0);
    if (f->id == FC_CAN_ID_SYNC) {
        if (f->dlc != 1 || f->fd)
            return FC_E_CAN_DLC;
        m.kind = FC_CAN_KIND_SYNC;
        m.counter = f->data[0];
        *msg = m;
        return FC_OK;
    }
    if (f->id >= FC_CAN_ID_REFERENCE && f->id < FC_CAN_ID_REFERENCE + (uint32_t)c->reference.parts) {
        m.kind = FC_CAN_KIND_REFERENCE;
        m.part = (int)(f->id - FC_CAN_ID_REFERENCE);
        g = &c->reference;
    } else if (f->id > FC_CAN_ID_STATE &&
               f->id < FC_CAN_ID_STATE + FC_CAN_STATE_PART_STRIDE * (uint32_t)c->state.parts &&
               (f->id - FC_CAN_ID_STATE) % FC_CAN_STATE_PART_STRIDE >= 1 &&
               (f->id - FC_CAN_ID_STATE) % FC_CAN_STATE_PART_STRIDE <= FC_CAN_MAX_AGENT) {
        m.kind = FC_CAN_KIND_STATE;
        m.part = (int)((f->id - FC_CAN_ID_STATE) / FC_CAN_STATE_PART_STRIDE);
        m.agent = (int)((f->id - FC_CAN_ID_STATE) % FC_CAN_STATE_PART_STRIDE);
        g = &c->state;
    } else {
        return FC_E_CAN_ID;
    }
    if (f->dlc != g->dlc || f->fd != g->fd)
        return FC_E_CAN_DLC;
    if (g->fd) {
        if (fc_can_crc16(f->id, f->data, g->dlc - CRC16_BYTES) != get_le(f->data + g->dlc - CRC16_BYTES, CRC16_BYTES))
            return FC_E_CAN_CRC;
    } else if (fc_can_crc8(f->id, f->data, g->dlc - 1) != f->data[g->dlc - 1]) {
        return FC_E_CAN_CRC;
    }
    m.first = m.part * g->per_frame;
    m.count = g->layout.n_values - m.first < g->per_frame ? g->layout.n_values - m.first : g->per_frame;
    const int bytes = value_bytes(g->layout.encoding);
    for (int k = 0; k < m.count; k++) {
        int valid;
        if (g->fd)
            m.value[k] = float32_value(get_le(f->data + 4 * k, 4), &valid);
        else
            m.value[k] = fixed_value(get_le(f->data + bytes * k, bytes), bytes, g->layout.lsb[m.first + k], &valid);
        if (!valid)
            m.invalid = (uint8_t)(m.invalid | (1u << k));
    }
    m.counter = f->data[counter_offset(g)];
    *msg = m;
    return FC_OK;
}

/* ---- processor-in-the-loop frames: a float32 group of n (sensor) or 2 (actuator) values ---- */
static fc_status pil_group(int n, fc_can_group *g)
{
    fc_can_layout l;
    l.encoding = FC_CAN_FLOAT32;
    l.n_values = n;
    for (int k = 0; k < FC_CAN_MAX_VALUES; k++)
        l.lsb[k] = FC_R(0);
    return group_init(g, &l);
}

fc_status fc_can_pack_sensor(int agent, int n, const fc_real *x, uint8_t counter, fc_can_frame *out)
{
    if (!x || !out)
        return FC_E_NULL;
    if (agent < 1 || agent > FC_CAN_MAX_AGENT)
        return FC_E_CAN_AGENT;
    if (n < 1 || n > FC_MAX_ORDER)
        return FC_E_CAN_VALUES;
    fc_can_group g;
    const fc_status st = pil_group(n, &g);
    if (st != FC_OK)
        return st;
    return pack_group(&g, (uint32_t)(FC_CAN_ID_SENSOR + agent), 0, x, counter, out, NULL);
}

fc_status fc_can_pack_actuator(int agent, fc_real qu, fc_real u, uint8_t counter, fc_can_frame *out)
{
    if (!out)
        return FC_E_NULL;
    if (agent < 1 || agent > FC_CAN_MAX_AGENT)
        return FC_E_CAN_AGENT;
    fc_can_group g;
    const fc_status st = pil_group(2, &g);
    if (st != FC_OK)
        return st;
    const fc_real v[FC_CAN_MAX_VALUES] = {qu, u}; /* the group's size: the analyzers cannot see that it reads 2 */
    return pack_group(&g, (uint32_t)(FC_CAN_ID_ACTUATOR + agent), 0, v, counter, out, NULL);
}

fc_status fc_can_unpack_pil(int n, const fc_can_frame *f, fc_can_message *msg)
{
    if (!f || !msg)
        return FC_E_NULL;
    if (n < 1 || n > FC_MAX_ORDER)
        return FC_E_CAN_VALUES;
    fc_can_message m;
    m.part = m.first = 0;
    m.invalid = 0;
    for (int k = 0; k < FC_CAN_MAX_VALUES; k++)
        m.value[k] = FC_R(0);
    if (f->id > FC_CAN_ID_SENSOR && f->id <= FC_CAN_ID_SENSOR + FC_CAN_MAX_AGENT) {
        m.kind = FC_CAN_KIND_SENSOR;
        m.agent = (int)(f->id - FC_CAN_ID_SENSOR);
        m.count = n;
    } else if (f->id > FC_CAN_ID_ACTUATOR && f->id <= FC_CAN_ID_ACTUATOR + FC_CAN_MAX_AGENT) {
        m.kind = FC_CAN_KIND_ACTUATOR;
        m.agent = (int)(f->id - FC_CAN_ID_ACTUATOR);
        m.count = 2;
    } else {
        return FC_E_CAN_ID;
    }
    fc_can_group g;
    const fc_status st = pil_group(m.count, &g);
    if (st != FC_OK)
        return st;
    if (f->dlc != g.dlc || !f->fd)
        return FC_E_CAN_DLC;
    if (fc_can_crc16(f->id, f->data, g.dlc - CRC16_BYTES) != get_le(f->data + g.dlc - CRC16_BYTES, CRC16_BYTES))
        return FC_E_CAN_CRC;
    for (int k = 0; k < m.count; k++) {
        int valid;
        m.value[k] = float32_value(get_le(f->data + 4 * k, 4), &valid);
        if (!valid)
            m.invalid = (uint8_t)(m.invalid | (1u << k));
    }
    m.counter = f->data[counter_offset(&g)];
    *msg = m;
    return FC_OK;
}

fc_status fc_can_counter_tick(uint8_t counter, long now, long *tick)
{
    if (!tick)
        return FC_E_NULL;
    const long now_mod = ((now % 256) + 256) % 256; /* C's % truncates toward 0 for negative now */
    const long back = (now_mod - (long)counter + 256) % 256;
    if (now < LONG_MIN + back) /* the tick would not fit in a long */
        return FC_E_CAN_TICK;
    *tick = now - back;
    return FC_OK;
}
