/* fc_can.c - pack and check the protocol's frames. */
#include "pyfc/fc_can.h"
#include "fc_math.h"

#ifdef FC_REAL_FLOAT
#define FC_ROUND roundf
#else
#define FC_ROUND round
#endif

fc_status fc_can_codec_init(fc_can_codec *c, fc_real state_lsb, fc_real reference_lsb)
{
    if (!c)
        return FC_E_NULL;
    if (!FC_IS_FINITE(state_lsb) || !(state_lsb > FC_R(0)) || !FC_IS_FINITE(reference_lsb) ||
        !(reference_lsb > FC_R(0)))
        return FC_E_CAN_LSB;
    c->state_lsb = state_lsb;
    c->reference_lsb = reference_lsb;
    return FC_OK;
}

int fc_can_parts(int n_values)
{
    if (n_values < 1 || n_values > FC_CAN_VALUES_PER_FRAME * FC_CAN_MAX_PARTS)
        return 0;
    return (n_values + FC_CAN_VALUES_PER_FRAME - 1) / FC_CAN_VALUES_PER_FRAME;
}

uint8_t fc_can_crc8(uint32_t id, const uint8_t *data, int len)
{
    uint8_t crc = 0xFFu;
    uint8_t head[2] = {(uint8_t)(id & 0xFFu), (uint8_t)((id >> 8) & 0x07u)};
    for (int i = 0; i < 2 + len; i++) {
        crc = (uint8_t)(crc ^ (i < 2 ? head[i] : data[i - 2]));
        for (int b = 0; b < 8; b++) {
            const unsigned shifted = (unsigned)crc << 1;
            crc = (uint8_t)((crc & 0x80u) ? (shifted ^ 0x1Du) : shifted);
        }
    }
    return (uint8_t)(crc ^ 0xFFu);
}

fc_status fc_can_pack_sync(uint8_t counter, fc_can_frame *out)
{
    if (!out)
        return FC_E_NULL;
    out->id = FC_CAN_ID_SYNC;
    out->dlc = 1;
    for (int i = 0; i < 8; i++)
        out->data[i] = 0;
    out->data[0] = counter;
    return FC_OK;
}

static fc_status pack_values(uint32_t id, fc_real lsb, const fc_real *values, int n, uint8_t counter,
                             fc_can_frame *out)
{
    if (!values || !out)
        return FC_E_NULL;
    if (n < 1 || n > FC_CAN_VALUES_PER_FRAME)
        return FC_E_CAN_VALUES;
    int16_t raw[FC_CAN_VALUES_PER_FRAME] = {0, 0, 0};
    for (int k = 0; k < n; k++) {
        if (!FC_IS_FINITE(values[k]))
            return FC_E_NONFINITE_INPUT;
        const fc_real r = FC_ROUND(values[k] / lsb);
        if (r < FC_R(-32768) || r > FC_R(32767))
            return FC_E_CAN_RANGE;
        raw[k] = (int16_t)r;
    }
    out->id = id;
    out->dlc = 8;
    for (int k = 0; k < FC_CAN_VALUES_PER_FRAME; k++) {
        const uint16_t u = (uint16_t)raw[k];
        out->data[2 * k] = (uint8_t)(u & 0xFFu);
        out->data[2 * k + 1] = (uint8_t)(u >> 8);
    }
    out->data[6] = counter;
    out->data[7] = fc_can_crc8(id, out->data, 7);
    return FC_OK;
}

fc_status fc_can_pack_reference(const fc_can_codec *c, int part, const fc_real *values,
                                int n_values, uint8_t counter, fc_can_frame *out)
{
    if (!c)
        return FC_E_NULL;
    if (part < 0 || part >= FC_CAN_MAX_PARTS)
        return FC_E_CAN_PART;
    return pack_values((uint32_t)(FC_CAN_ID_REFERENCE + part), c->reference_lsb, values, n_values,
                       counter, out);
}

fc_status fc_can_pack_state(const fc_can_codec *c, int agent, int part, const fc_real *values,
                            int n_values, uint8_t counter, fc_can_frame *out)
{
    if (!c)
        return FC_E_NULL;
    if (agent < 1 || agent > FC_CAN_MAX_AGENT)
        return FC_E_CAN_AGENT;
    if (part < 0 || part >= FC_CAN_MAX_PARTS)
        return FC_E_CAN_PART;
    const uint32_t id = (uint32_t)(FC_CAN_ID_STATE + FC_CAN_STATE_PART_STRIDE * part + agent);
    return pack_values(id, c->state_lsb, values, n_values, counter, out);
}

fc_status fc_can_unpack(const fc_can_codec *c, const fc_can_frame *f, fc_can_message *msg)
{
    if (!c || !f || !msg)
        return FC_E_NULL;
    fc_can_message m;
    fc_real lsb;
    m.agent = m.part = 0;
    if (f->id == FC_CAN_ID_SYNC) {
        if (f->dlc != 1)
            return FC_E_CAN_DLC;
        m.kind = FC_CAN_KIND_SYNC;
        m.counter = f->data[0];
        for (int k = 0; k < FC_CAN_VALUES_PER_FRAME; k++)
            m.value[k] = FC_R(0);
        *msg = m;
        return FC_OK;
    }
    if (f->id >= FC_CAN_ID_REFERENCE && f->id < FC_CAN_ID_REFERENCE + FC_CAN_MAX_PARTS) {
        m.kind = FC_CAN_KIND_REFERENCE;
        m.part = (int)(f->id - FC_CAN_ID_REFERENCE);
        lsb = c->reference_lsb;
    } else if (f->id > FC_CAN_ID_STATE &&
               f->id < FC_CAN_ID_STATE + FC_CAN_STATE_PART_STRIDE * FC_CAN_MAX_PARTS &&
               (f->id - FC_CAN_ID_STATE) % FC_CAN_STATE_PART_STRIDE >= 1 &&
               (f->id - FC_CAN_ID_STATE) % FC_CAN_STATE_PART_STRIDE <= FC_CAN_MAX_AGENT) {
        m.kind = FC_CAN_KIND_STATE;
        m.part = (int)((f->id - FC_CAN_ID_STATE) / FC_CAN_STATE_PART_STRIDE);
        m.agent = (int)((f->id - FC_CAN_ID_STATE) % FC_CAN_STATE_PART_STRIDE);
        lsb = c->state_lsb;
    } else {
        return FC_E_CAN_ID;
    }
    if (f->dlc != 8)
        return FC_E_CAN_DLC;
    if (fc_can_crc8(f->id, f->data, 7) != f->data[7])
        return FC_E_CAN_CRC;
    for (int k = 0; k < FC_CAN_VALUES_PER_FRAME; k++) {
        const uint16_t u = (uint16_t)((unsigned)f->data[2 * k] | ((unsigned)f->data[2 * k + 1] << 8));
        const int16_t raw = (int16_t)(u >= 0x8000u ? (int)u - 0x10000 : (int)u); /* two's complement, no impl.-defined cast */
        m.value[k] = (fc_real)raw * lsb;
    }
    m.counter = f->data[6];
    *msg = m;
    return FC_OK;
}

long fc_can_counter_tick(uint8_t counter, long now)
{
    const long now_mod = ((now % 256) + 256) % 256; /* C's % truncates toward 0 for negative now */
    const long back = (now_mod - (long)counter + 256) % 256;
    return now - back;
}
