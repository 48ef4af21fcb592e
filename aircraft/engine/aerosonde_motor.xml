<?xml version="1.0"?>
<!--
  Aerosonde electric motor: shaft power = throttle x maximum power.  The book's motor
  (KV 145 rpm/V, 0.042 ohm, 1.5 A no-load, 44.4 V) can deliver over 1 kW at cruise; the
  maximum is set so that the full-throttle climb at cruise speed is a few m/s.
-->
<electric_engine name="aerosonde_motor">
  <power unit="WATTS"> 1100.0 </power>
</electric_engine>
