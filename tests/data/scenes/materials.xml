<scene version="3.0.0">
    <bsdf type="twosided" id="two">
        <bsdf type="diffuse"><rgb name="reflectance" value="0.1, 0.2, 0.3"/></bsdf>
    </bsdf>
    <shape type="rectangle" id="textured">
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="assets/checker.png"/>
                <string name="filter_type" value="nearest"/>
                <string name="wrap_mode" value="clamp"/>
                <transform name="to_uv"><scale value="2"/></transform>
            </texture>
        </bsdf>
    </shape>
    <shape type="rectangle" id="raw">
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="assets/checker.png"/>
                <boolean name="raw" value="true"/>
            </texture>
        </bsdf>
    </shape>
    <shape type="rectangle" id="grey_alpha">
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="assets/grey_alpha.png"/>
                <string name="format" value="variant"/>
            </texture>
        </bsdf>
    </shape>
    <shape type="rectangle" id="two_sided"><ref id="two"/></shape>
    <shape type="rectangle" id="metal">
        <bsdf type="roughconductor">
            <string name="material" value="Au"/>
            <float name="alpha" value="0.1"/>
        </bsdf>
    </shape>
    <emitter type="spot" id="spot">
        <rgb name="intensity" value="5"/>
        <float name="cutoff_angle" value="30"/>
        <transform name="to_world"><translate value="0, 0, 2"/></transform>
    </emitter>
    <emitter type="point" id="point">
        <point name="position" value="1, 2, 3"/>
        <spectrum name="intensity" value="7"/>
    </emitter>
    <emitter type="constant"/>
    <integrator type="moment">
        <integrator type="direct"/>
    </integrator>
</scene>
